"""Check the app's and the core's format strings against the Crazyflie firmware's printf.

Every ``DEBUG_PRINT`` of the firmware (and ``consolePrintf``, ``uartPrintf``,
``DEBUG_PRINT_OS``, ``eprintf``) ends in ``eprintf`` (crazyflie-firmware
``src/utils/src/eprintf.c``), a small printf of its own. Its rules, as read from that file
at commit 2a18fc2 (no code of it is used here):

* ``%%`` prints ``%``;
* after ``%``, any ``0`` characters select zero padding, then decimal digits a width;
* then, until the next letter, a ``.`` followed by at most ONE digit sets the precision;
  any other character that is not a letter (a second precision digit, ``-``, ``+``, space,
  ``#``, ``*``, or the end of the string) is never consumed and **the loop never ends**:
  ``%.16s``, ``%-5d``, ``%+d``, ``%.10f`` and a ``%`` at the end hang the calling task;
* the letter: ``d`` / ``i`` (int), ``u`` (unsigned), ``x`` / ``X`` (unsigned, hex, padded
  to the width, 16 digits at most), ``c`` (int), ``s`` (``char *``), ``f`` (double,
  ``precision`` decimals, 6 by default), ``l`` or ``ll`` followed by ``d i u x X`` (long,
  long long). After ``l`` / ``ll`` any other letter consumes the argument and prints
  nothing; at the end of the string it reads past the terminator;
* any other letter (``p``, ``e``, ``g``, ``o``, ``h``, ``z``, ``F`` ...) prints nothing and
  consumes no argument, so every later conversion reads the wrong one;
* a width is used by ``x`` / ``X`` only, a precision by ``f`` only (``%.0f`` prints one
  decimal, as eprintf computes 10^0 as 10, and ``%.f`` six); elsewhere they are ignored.

A problem is a ``hang`` (eprintf never returns), an ``overread`` (it reads past the end of
the string) or a ``misprint`` (the output is not what C's printf would print, or the
arguments do not match the conversions); a format that is not a string literal (or a
``#define`` of one in the same file) cannot be checked and is reported as ``unchecked``.

    python firmware/tools/eprintf_check.py [FILE_OR_DIR ...]   # default: app/src and core

exits 1 and lists the problems if there is any.
"""

from __future__ import annotations

import re
import sys
from dataclasses import dataclass
from pathlib import Path

from clae_hw.csource import blank_comments, call_args

FIRMWARE = Path(__file__).resolve().parent.parent
DEFAULT_PATHS = (FIRMWARE / "app" / "src", FIRMWARE / "core")

INTEGER = "diuxX"
# conversions eprintf prints, and the argument each consumes
CONVERSIONS = {"d": "int", "i": "int", "u": "unsigned", "x": "unsigned", "X": "unsigned",
               "c": "int", "s": "char *", "f": "double"}
MAX_HEX_WIDTH = 16

# printing calls: name -> (index of the format argument, whether arguments follow it, and
# whether DEBUG_MODULE ": " is prepended as the firmware's DEBUG_FMT does)
CALLS = {
    "DEBUG_PRINT": (0, True, True),
    "DEBUG_PRINT_OS": (0, True, True),
    "consolePrintf": (0, True, False),
    "uartPrintf": (0, True, False),
    "uart1Printf": (0, True, False),
    "eprintf": (1, True, False),
}


@dataclass(frozen=True)
class Conversion:
    """One conversion of a format: its text and the argument it consumes (None: none)."""

    text: str
    argument: str | None


@dataclass(frozen=True)
class Problem:
    kind: str  # hang, overread, misprint, unchecked
    message: str
    file: str = ""
    line: int = 0
    call: str = ""

    def __str__(self) -> str:
        where = f"{self.file}:{self.line}: " if self.file else ""
        call = f"{self.call}: " if self.call else ""
        return f"{where}{call}{self.kind}: {self.message}"


def parse_format(fmt: str) -> tuple[list[Conversion], list[Problem]]:
    """The conversions eprintf makes of ``fmt`` and the problems it has with it."""
    conversions: list[Conversion] = []
    problems: list[Problem] = []
    i, n = 0, len(fmt)
    while i < n:
        if fmt[i] != "%":
            i += 1
            continue
        start = i
        i += 1
        if i < n and fmt[i] == "%":
            i += 1
            continue
        zero = False
        while i < n and fmt[i] == "0":
            zero = True
            i += 1
        width = ""
        while i < n and fmt[i].isdigit():
            width += fmt[i]
            i += 1
        dot, precision = False, None  # a '.' (C: precision 0 without a digit), its digit
        while True:  # eprintf's scan up to the conversion letter
            if i >= n:
                problems.append(Problem("hang", f"{fmt[start:]!r} ends the string before a "
                                        "conversion letter: eprintf loops forever"))
                return conversions, problems
            c = fmt[i]
            if c.isascii() and c.isalpha():
                break
            if c != ".":
                problems.append(Problem(
                    "hang", f"{fmt[start:i + 1]!r}: eprintf stops at {c!r} (it takes '0' "
                    "padding, a width, and '.' with at most one digit, then a letter) and "
                    "loops forever"))
                return conversions, problems
            i += 1
            dot = True
            if i < n and fmt[i].isdigit():
                precision = fmt[i]
                i += 1
        letter = fmt[i]
        i += 1
        length = ""
        if letter == "l":
            length = "l"
            if i < n and fmt[i] == "l":
                length = "ll"
                i += 1
            if i >= n:
                problems.append(Problem("overread", f"{fmt[start:]!r}: eprintf reads the "
                                        "character after the end of the string"))
                return conversions, problems
            letter = fmt[i]
            i += 1
        text = fmt[start:i]
        kind = "long long" if length == "ll" else "long" if length else None
        if length and letter not in INTEGER:
            problems.append(Problem("misprint", f"{text!r}: eprintf takes only "
                                    f"{', '.join(length + c for c in INTEGER)}; this "
                                    "consumes the argument and prints nothing"))
            conversions.append(Conversion(text, kind))
            continue
        if not length and letter not in CONVERSIONS:
            problems.append(Problem("misprint", f"{text!r}: eprintf has no conversion "
                                    f"{letter!r}; it prints nothing and consumes no argument "
                                    "(every later argument is misread)"))
            conversions.append(Conversion(text, None))
            continue
        argument = f"unsigned {kind}" if length and letter in "uxX" else (
            kind or CONVERSIONS[letter])
        conversions.append(Conversion(text, argument))
        hexadecimal = letter in "xX"
        if (width or zero) and not hexadecimal:
            problems.append(Problem("misprint", f"{text!r}: eprintf ignores a width or '0' "
                                    "padding except for x / X"))
        if hexadecimal and width and int(width) > MAX_HEX_WIDTH:
            problems.append(Problem("misprint", f"{text!r}: eprintf pads hex to "
                                    f"{MAX_HEX_WIDTH} digits at most"))
        if dot and letter != "f":
            problems.append(Problem("misprint", f"{text!r}: eprintf ignores a precision "
                                    "except for f"))
        if letter == "f" and dot and precision in (None, "0"):
            problems.append(Problem("misprint", f"{text!r}: a precision of 0 prints "
                                    f"{'one decimal' if precision else 'six decimals'} in "
                                    "eprintf"))
    return conversions, problems


def check_format(fmt: str, arguments: int | None = None) -> list[Problem]:
    """The problems of one format string, and, with ``arguments`` (how many follow it),
    whether they match what eprintf consumes."""
    conversions, problems = parse_format(fmt)
    if arguments is not None and not any(p.kind in ("hang", "overread") for p in problems):
        consumed = sum(c.argument is not None for c in conversions)
        if consumed != arguments:
            problems.append(Problem("misprint", f"{fmt!r} consumes {consumed} argument(s), "
                                    f"the call passes {arguments}"))
    return problems


# --- C source scanning ------------------------------------------------------------------

_ESCAPES = {"n": "\n", "t": "\t", "r": "\r", "0": "\0", "\\": "\\", '"': '"', "'": "'",
            "a": "\a", "b": "\b", "f": "\f", "v": "\v", "?": "?"}


def _decode_literal(body: str) -> str:
    out, i = [], 0
    while i < len(body):
        c = body[i]
        if c != "\\":
            out.append(c)
            i += 1
            continue
        nxt = body[i + 1]
        if nxt == "x":
            digits = re.match(r"[0-9a-fA-F]+", body[i + 2:]).group()
            out.append(chr(int(digits, 16)))
            i += 2 + len(digits)
        elif nxt in "01234567":
            digits = re.match(r"[0-7]{1,3}", body[i + 1:]).group()
            out.append(chr(int(digits, 8)))
            i += 1 + len(digits)
        else:
            out.append(_ESCAPES.get(nxt, nxt))
            i += 2
    return "".join(out)


_TOKEN = re.compile(r'\s*(?:"((?:[^"\\]|\\.)*)"|([A-Za-z_]\w*))', re.S)


def literal_value(expression: str, macros: dict[str, str]) -> str | None:
    """The string of an expression made of adjacent string literals and macros that name
    string literals; None for anything else."""
    parts, i = [], 0
    expression = expression.strip()
    if not expression:
        return None
    while i < len(expression):
        match = _TOKEN.match(expression, i)
        if not match:
            return None
        if match.group(1) is not None:
            parts.append(_decode_literal(match.group(1)))
        elif match.group(2) in macros:
            parts.append(macros[match.group(2)])
        else:
            return None
        i = match.end()
        if not expression[i:].strip():
            break
    return "".join(parts)


_DEFINE = re.compile(r'^[ \t]*#[ \t]*define[ \t]+(\w+)[ \t]+((?:"(?:[^"\\\n]|\\.)*"[ \t]*)+)$',
                     re.M)
_CALL = re.compile(r"\b(" + "|".join(sorted(CALLS, key=len, reverse=True)) + r")\s*\(")


@dataclass(frozen=True)
class Call:
    file: str
    line: int
    name: str
    format: str | None
    arguments: int


def find_calls(source: str, file: str = "") -> list[Call]:
    """Every printing call of a C source (outside comments and preprocessor lines)."""
    text = blank_comments(source)
    macros: dict[str, str] = {}
    for match in _DEFINE.finditer(text):
        value = literal_value(match.group(2), macros)
        if value is not None:
            macros[match.group(1)] = value
    calls = []
    for match in _CALL.finditer(text):
        line_start = text.rfind("\n", 0, match.start()) + 1
        if text[line_start:match.start()].lstrip().startswith("#"):
            continue  # a macro definition, not a call
        if _inside_literal(text, line_start, match.start()):
            continue
        split = call_args(text, match.end() - 1)
        if split is None:
            continue
        args, _ = split
        name = match.group(1)
        index, _, prefixed = CALLS[name]
        line = text.count("\n", 0, match.start()) + 1
        if len(args) <= index:
            calls.append(Call(file, line, name, None, 0))
            continue
        fmt = literal_value(args[index], macros)
        if fmt is not None and prefixed and "DEBUG_MODULE" in macros:
            fmt = macros["DEBUG_MODULE"] + ": " + fmt
        calls.append(Call(file, line, name, fmt, len(args) - index - 1))
    return calls


def _inside_literal(text: str, start: int, position: int) -> bool:
    i, quote = start, None
    while i < position:
        c = text[i]
        if quote:
            if c == "\\":
                i += 1
            elif c == quote:
                quote = None
        elif c in "\"'":
            quote = c
        i += 1
    return quote is not None


def check_source(source: str, file: str = "") -> list[Problem]:
    problems = []
    for call in find_calls(source, file):
        if call.format is None:
            problems.append(Problem("unchecked", "the format is not a string literal",
                                    call.file, call.line, call.name))
            continue
        for p in check_format(call.format, call.arguments):
            problems.append(Problem(p.kind, p.message, call.file, call.line, call.name))
    return problems


def source_files(paths) -> list[Path]:
    files: list[Path] = []
    for path in map(Path, paths):
        if path.is_dir():
            files += sorted(p for p in path.rglob("*") if p.suffix in (".c", ".h"))
        else:
            files.append(path)
    return files


def check_paths(paths=DEFAULT_PATHS) -> tuple[list[Call], list[Problem]]:
    """Every printing call of the C files under ``paths`` and their problems."""
    calls, problems = [], []
    for path in source_files(paths):
        source = path.read_text()
        calls += find_calls(source, str(path))
        problems += check_source(source, str(path))
    return calls, problems


def main(argv: list[str]) -> int:
    calls, problems = check_paths(argv or DEFAULT_PATHS)
    for problem in problems:
        print(problem)
    print(f"{len(calls)} printing call(s) checked against eprintf's rules, "
          f"{len(problems)} problem(s)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
