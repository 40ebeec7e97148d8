"""Reading C sources as text: comments blanked out, the arguments of a call. Shared by the
software Crazyflie's reading of the app's params (``clae_hw.appsource``) and the firmware's
format check (``firmware/tools/eprintf_check.py``)."""

from __future__ import annotations

import re


def blank_comments(source: str) -> str:
    """The source with comments replaced by spaces (newlines kept), literals untouched."""
    out, i, n = [], 0, len(source)
    while i < n:
        c = source[i]
        if c in "\"'":
            j = i + 1
            while j < n and source[j] != c:
                j += 2 if source[j] == "\\" else 1
            out.append(source[i:j + 1])
            i = j + 1
        elif source.startswith("//", i):
            j = source.find("\n", i)
            j = n if j < 0 else j
            out.append(" " * (j - i))
            i = j
        elif source.startswith("/*", i):
            j = source.find("*/", i + 2)
            j = n if j < 0 else j + 2
            out.append(re.sub(r"[^\n]", " ", source[i:j]))
            i = j
        else:
            out.append(c)
            i += 1
    return "".join(out)


def call_args(source: str, open_paren: int) -> tuple[list[str], int] | None:
    """The top-level arguments of the call whose '(' is at ``open_paren``, and the index
    after its ')'; None if the parentheses do not close."""
    depth, i, n = 0, open_paren, len(source)
    args, start = [], open_paren + 1
    while i < n:
        c = source[i]
        if c in "\"'":
            j = i + 1
            while j < n and source[j] != c:
                j += 2 if source[j] == "\\" else 1
            i = j + 1
            continue
        if c in "([{":
            depth += 1
        elif c in ")]}":
            depth -= 1
            if depth == 0:
                args.append(source[start:i].strip())
                return ([] if args == [""] else args), i + 1
        elif c == "," and depth == 1:
            args.append(source[start:i].strip())
            start = i + 1
        i += 1
    return None
