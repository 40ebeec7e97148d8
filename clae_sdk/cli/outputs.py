"""Where the CLI writes: every ``--out``-like path is checked writable before any work, and
remembered, so that an interrupted command says what it kept and how to continue.

An output option is a path-typed option named ``out`` or ``*_out``. Its ``metavar`` says
what it names: ``FILE`` (or ``STEM``, a file-name prefix) or ``DIR``; without one, a path
with a suffix (``result.json``) is a file and one without is a directory. A file must not
be an existing directory; a directory must not be an existing file; and the nearest
existing directory above either must take a new file (tried with a temporary file, which
also catches read-only and pseudo file systems such as ``/proc``).
"""

from __future__ import annotations

import shlex
import tempfile
import typing
from pathlib import Path
from typing import Any

import typer

_kept: list[Path] = []
_resumable: list[bool] = []


def writable_problem(path: Path, directory: bool) -> str | None:
    """Why ``path`` (a directory when ``directory``, else a file) cannot be written, or
    None when it can."""
    if directory and path.exists() and not path.is_dir():
        return f"{path} is a file, not a directory"
    if not directory and path.is_dir():
        return f"{path} is a directory; give a file path"
    parent = path if directory else path.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir():
        return f"{parent} is not a directory"
    try:
        with tempfile.TemporaryFile(dir=parent):
            pass
    except OSError as exc:
        return f"{parent} is not writable ({exc.strerror or exc})"
    return None


def _path_typed(param: Any) -> bool:
    """A path-typed parameter: typer's annotation ``Path`` or ``Path | None``."""
    annotation = getattr(getattr(param, "type_descriptor", None), "validation_annotation",
                         None)
    return annotation is Path or Path in typing.get_args(annotation)


def _is_output(param: Any) -> bool:
    name = param.name or ""
    return getattr(param, "param_type_name", "") == "option" and _path_typed(param) and \
        (name == "out" or name.endswith("_out"))


def _wants_directory(param: Any, path: Path) -> bool:
    metavar = (getattr(param, "metavar", None) or "").upper()
    if metavar in ("FILE", "STEM"):
        return False
    if metavar == "DIR":
        return True
    return not path.suffix


def guard_outputs(command: Any) -> None:
    """Make every output option of ``command`` and its subcommands refuse a path it cannot
    write (a usage error naming the option), and remember the paths and whether the
    command takes ``--resume`` (for this invocation: what earlier ones noted is forgotten)."""
    _kept.clear()
    _resumable.clear()
    _guard(command)


def _guard(command: Any) -> None:
    for param in command.params:
        if _is_output(param):
            param.process_value = _checked(param.process_value, param)
        elif param.name == "resume":
            param.process_value = _noting_resume(param.process_value)
    for sub in getattr(command, "commands", {}).values():
        _guard(sub)


def _checked(process: Any, param: Any) -> Any:
    def checked(ctx: Any, value: Any) -> Any:
        value = process(ctx, value)
        if value is not None:
            path = Path(value)
            problem = writable_problem(path, _wants_directory(param, path))
            if problem is not None:
                raise typer.BadParameter(f"cannot write there: {problem}", ctx=ctx, param=param)
            _kept.append(path)
        return value

    return checked


def _noting_resume(process: Any) -> Any:
    def noted(ctx: Any, value: Any) -> Any:
        _resumable.append(True)
        return process(ctx, value)

    return noted


def interrupted_message(argv: list[str]) -> str:
    """What an interrupted command tells its user: what was kept and, for a command that
    takes ``--resume``, the command line that continues."""
    kept = ", ".join(str(p) for p in dict.fromkeys(_kept))
    lines = ["interrupted: " + (f"what was written so far is kept in {kept}" if kept else
                                "nothing half-written is left behind (every file is "
                                "written whole)")]
    if _resumable:
        args = list(argv) + ([] if "--resume" in argv else ["--resume"])
        lines.append("continue with: clae " + " ".join(shlex.quote(a) for a in args))
    return "\n".join(lines)
