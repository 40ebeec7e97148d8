"""Read the firmware app's params and log groups from its C source, so the software
Crazyflie serves exactly what the app declares.

``firmware/app/src/clae_app_params.c`` is parsed at server start-up:
``PARAM_GROUP_START(g)`` / ``PARAM_ADD*(TYPE [| FLAGS], name, &addr [, cb])`` /
``PARAM_GROUP_STOP(g)`` and ``LOG_GROUP_START(g)`` / ``LOG_ADD*(TYPE, name, &addr)`` /
``LOG_GROUP_STOP(g)``. Defaults come, best effort, from the designated initializer of the
struct the address points into (``.goal = {0.0f, 0.0f, 1.0f}``), with ``#define`` and enum
constants of the app's and core's headers; anything not resolvable is 0. Entries the parser
does not understand are skipped with a warning, never an error.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from clae_hw.csource import blank_comments, call_args
from clae_hw.stock_toc import STANDARD_LOGS, STANDARD_PARAMS
from clae_hw.toc import (
    LOG_FLAG_NAMES,
    LOG_TYPE_NAMES,
    MAX_NAME_BYTES,
    PARAM_FLAG_NAMES,
    PARAM_TYPE_NAMES,
    Toc,
    TocEntry,
)

#: environment variable naming another app params source file
SOURCE_ENV = "CLAE_FW_APP_PARAMS"
_MACRO = re.compile(r"\b((?:PARAM|LOG)_(?:GROUP_START|GROUP_STOP|ADD\w*))\s*\(")
_NUMBER = re.compile(r"^[-+]?(0[xX][0-9a-fA-F]+|\d+\.?\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?)"
                     r"[uUlLfF]*$")
_DEFINE = re.compile(r"^\s*#\s*define\s+(\w+)\s+(.+?)\s*$", re.M)
_ENUM = re.compile(r"\benum\b[^{;]*\{([^}]*)\}", re.S)
_ADDRESS = re.compile(r"^&\s*(\w+)((?:\s*\.\s*\w+|\s*\[\s*\d+\s*\])*)$")


def default_source() -> Path:
    """``$CLAE_FW_APP_PARAMS`` or the repository's ``firmware/app/src/clae_app_params.c``."""
    env = os.environ.get(SOURCE_ENV)
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "firmware" / "app" / "src" / "clae_app_params.c"


@dataclass
class AppDeclarations:
    """What the app source declares: params, log variables and what was skipped.

    ``param_addresses`` / ``log_addresses`` map each ``group.name`` to the C variable it
    points at, normalized (``clae_app_settings.goal[0]``), so that a ground station can find
    a param by the struct field it sets rather than by its (renameable) name.
    ``constants`` are the ``#define`` and enum values of the app's and the core's headers."""

    params: list[TocEntry] = field(default_factory=list)
    logs: list[TocEntry] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    param_addresses: dict[str, str] = field(default_factory=dict)
    log_addresses: dict[str, str] = field(default_factory=dict)
    constants: dict[str, str] = field(default_factory=dict)

    def constant(self, name: str) -> float | None:
        """The numeric value of a ``#define`` or enum constant, or None."""
        return _number(name, self.constants)


def _collect_constants(text: str, found: dict[str, str]) -> None:
    """Add the ``#define`` and enum constants of one (comment-free) C text."""
    for name, value in _DEFINE.findall(text):
        found.setdefault(name, value)
    for body in _ENUM.findall(text):
        counter = -1
        for item in body.split(","):
            if not item.strip():
                continue
            name, _, value = item.partition("=")
            resolved = _number(value, found) if value.strip() else None
            counter = int(resolved) if resolved is not None else counter + 1
            found.setdefault(name.strip(), str(counter))


def _constants(source: Path, text: str) -> dict[str, str]:
    """Constants of the source, the headers next to it and the core's headers."""
    found: dict[str, str] = {}
    _collect_constants(text, found)
    folders = [source.parent]
    if len(source.parents) > 2:
        folders.append(source.parents[2] / "core")
    for folder in folders:
        if folder.is_dir():
            for header_file in sorted(folder.glob("*.h")):
                _collect_constants(blank_comments(header_file.read_text(errors="replace")),
                                   found)
    return found


def _number(expr: str, constants: dict[str, str], depth: int = 0) -> float | None:
    """A literal or constant's value, or None."""
    expr = expr.strip()
    while expr.startswith("(") and expr.endswith(")"):
        expr = expr[1:-1].strip()
    if _NUMBER.match(expr):
        body = expr.rstrip("uUlLfF") if not expr.lower().startswith(("0x", "-0x", "+0x")) \
            else expr.rstrip("uUlL")
        try:
            return int(body, 0)
        except ValueError:
            return float(body)
    if depth < 8 and expr in constants:
        return _number(constants[expr], constants, depth + 1)
    return None


def _initializers(text: str) -> dict[str, object]:
    """``{variable: value-or-{field: ...}}`` from ``T v = {...};`` and ``T v = 3;``."""
    found: dict[str, object] = {}
    pattern = re.compile(r"\b(\w+)\s*(?:\[\s*\w*\s*\])?\s*=(?!=)\s*(\{|[^;{}]+;)")
    pos = 0
    while (match := pattern.search(text, pos)) is not None:
        name = match.group(1)
        if match.group(2) == "{":
            body, pos = _braced(text, match.end())
            found[name] = _parse_braced(body)
        else:
            found[name] = match.group(2)[:-1].strip()
            pos = match.end()
    return found


def _braced(text: str, start: int) -> tuple[str, int]:
    """The text between a ``{`` at ``start - 1`` and its matching ``}``."""
    depth, i = 1, start
    while i < len(text) and depth:
        depth += {"{": 1, "}": -1}.get(text[i], 0)
        i += 1
    return text[start:i - 1], i


def _parse_braced(body: str) -> object:
    """An initializer list: a dict for designated fields, else a list of items."""
    split = call_args(f"({body})", 0)
    items = split[0] if split is not None else []
    designated: dict[str, object] = {}
    positional: list[object] = []
    for item in items:
        if not item:
            continue
        value: object = item
        key = None
        if item.startswith("."):
            key, _, rest = item[1:].partition("=")
            key, value = key.strip(), rest.strip()
        if isinstance(value, str) and value.startswith("{") and value.endswith("}"):
            value = _parse_braced(value[1:-1])
        if key is None:
            positional.append(value)
        else:
            designated[key] = value
    return designated if designated else positional


def _default(address: str, inits: dict[str, object], constants: dict[str, str]) -> float:
    """The initial value at ``&var.field[i]``, or 0."""
    match = _ADDRESS.match(address.strip())
    if not match:
        return 0
    value: object = inits.get(match.group(1))
    for part in re.findall(r"\.\s*(\w+)|\[\s*(\d+)\s*\]", match.group(2)):
        if isinstance(value, dict) and part[0]:
            value = value.get(part[0])
        elif isinstance(value, list) and part[1]:
            index = int(part[1])
            value = value[index] if index < len(value) else None
        else:
            value = None
    if isinstance(value, str):
        number = _number(value, constants)
        return number if number is not None else 0
    return 0


def _type_byte(expr: str, names: dict[str, int], flags: dict[str, int],
               keep_flags: bool) -> int | None:
    """The type byte of ``PARAM_FLOAT | PARAM_RONLY``-style expressions, or None."""
    kind, extra = None, 0
    for token in (t.strip() for t in expr.split("|")):
        if token in names and kind is None:
            kind = names[token]
        elif token in flags:
            extra |= flags[token]
        else:
            return None
    if kind is None:
        return None
    return kind | extra if keep_flags else kind


def parse_app_source(path: Path | str | None = None) -> AppDeclarations:
    """The params and log variables an app source file declares, in source order."""
    source = Path(path) if path is not None else default_source()
    if not source.is_file():
        raise FileNotFoundError(
            f"firmware app params source {source} not found (set ${SOURCE_ENV} to its path)")
    text = blank_comments(source.read_text(errors="replace"))
    constants = _constants(source, text)
    inits = _initializers(text)
    out = AppDeclarations()
    group: dict[str, str | None] = {"PARAM": None, "LOG": None}
    pos = 0
    while (match := _MACRO.search(text, pos)) is not None:
        macro = match.group(1)
        line = text.count("\n", 0, match.start()) + 1
        split = call_args(text, match.end() - 1)
        if split is None:
            out.warnings.append(f"{source.name}:{line}: {macro}( never closes: the rest skipped")
            break
        args, pos = split
        family = macro.split("_", 1)[0]
        if macro.endswith("GROUP_START"):
            group[family] = args[0] if args and args[0].isidentifier() else None
            continue
        if macro.endswith("GROUP_STOP"):
            group[family] = None
            continue
        where = f"{source.name}:{line}: {macro}({', '.join(args)})"
        if group[family] is None:
            out.warnings.append(f"{where}: outside a group, skipped")
            continue
        if len(args) < 3 or not args[1].isidentifier():
            out.warnings.append(f"{where}: not understood, skipped")
            continue
        if family == "PARAM":
            type_byte = _type_byte(args[0], PARAM_TYPE_NAMES, PARAM_FLAG_NAMES, True)
        else:
            type_byte = _type_byte(args[0], LOG_TYPE_NAMES, LOG_FLAG_NAMES, False)
        if type_byte is None:
            out.warnings.append(f"{where}: unknown type {args[0]!r}, skipped")
            continue
        grp = group[family] or ""
        if len(grp) + len(args[1]) + 2 > MAX_NAME_BYTES:
            out.warnings.append(f"{where}: {grp}.{args[1]} is longer than the firmware allows")
        default = _default(args[2], inits, constants) if family == "PARAM" else 0
        entry = TocEntry(grp, args[1], type_byte, default)
        (out.params if family == "PARAM" else out.logs).append(entry)
        addresses = out.param_addresses if family == "PARAM" else out.log_addresses
        addresses.setdefault(entry.full_name, normalize_address(args[2]))
    out.constants = constants
    return out


def normalize_address(expr: str) -> str:
    """``&clae_app_settings . goal[ 0 ]`` -> ``clae_app_settings.goal[0]`` (other
    expressions: whitespace removed)."""
    return re.sub(r"\s+", "", expr).lstrip("&")


@dataclass(frozen=True)
class FirmwareTocs:
    """The param and log TOCs a software Crazyflie serves, and the parser's warnings."""

    params: Toc
    logs: Toc
    warnings: tuple[str, ...] = ()


def load_tocs(path: Path | str | None = None) -> FirmwareTocs:
    """The stock firmware groups (``clae_hw.stock_toc``: ``stabilizer.*``,
    ``stateEstimate.*``, ``kalman.*``, ``supervisor.*``, ...) followed by the app's, read from
    its source now (``default_source()`` unless ``path`` is given)."""
    app = parse_app_source(path)
    return FirmwareTocs(params=Toc([*STANDARD_PARAMS, *app.params], "param"),
                        logs=Toc([*STANDARD_LOGS, *app.logs], "log"),
                        warnings=tuple(app.warnings))
