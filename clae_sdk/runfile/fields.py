"""Field specifications of a run file, taken from the stage config dataclasses.

A :class:`FieldSpec` is one ``key = value`` of a section: its type hint, its default (read
from the dataclass or function the stage already has, never restated), a help line and
where the default comes from. :func:`dataclass_fields` and :func:`signature_fields` make
them; a field's help is the string literal written under it in the class body (the
``PPOConfig`` style), unless the schema gives one.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import textwrap
import typing
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class FieldSpec:
    """One field of a section."""

    name: str
    kind: Any
    default: Any
    help: str = ""
    source: str = ""
    minimum: float | None = None


def attribute_docs(cls: type) -> dict[str, str]:
    """The docstring written right under each annotated field of ``cls``'s body."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError, SyntaxError):
        return {}
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    docs: dict[str, str] = {}
    for node, after in zip(body, body[1:], strict=False):
        if (isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name)
                and isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant)
                and isinstance(after.value.value, str)):
            docs[node.target.id] = " ".join(after.value.value.split())
    return docs


def _default(field: dataclasses.Field) -> Any:
    if field.default is not dataclasses.MISSING:
        return field.default
    if field.default_factory is not dataclasses.MISSING:
        return field.default_factory()
    return None


def dataclass_fields(cls: type, only: Iterable[str] | None = None,
                     exclude: Iterable[str] = ()) -> list[FieldSpec]:
    """The fields of dataclass ``cls`` (in its order), optionally only / without some."""
    hints = typing.get_type_hints(cls)
    docs = attribute_docs(cls)
    keep = set(only) if only is not None else None
    skip = set(exclude)
    return [FieldSpec(f.name, hints[f.name], _default(f), docs.get(f.name, ""),
                      f"{cls.__name__}.{f.name}")
            for f in dataclasses.fields(cls)
            if f.name not in skip and (keep is None or f.name in keep)]


def signature_fields(func: Callable[..., Any], names: Iterable[str],
                     prefix: str = "") -> list[FieldSpec]:
    """Fields for parameters ``names`` of ``func`` (its annotations and defaults)."""
    hints = typing.get_type_hints(func)
    params = inspect.signature(func).parameters
    return [FieldSpec(prefix + name, hints[name], params[name].default, "",
                      f"{func.__name__}({name}=...)") for name in names]


def with_help(specs: Iterable[FieldSpec], help: dict[str, str],
              minimum: dict[str, float] | None = None) -> list[FieldSpec]:
    """``specs`` with the help lines (where given) and minimums of the schema."""
    minimum = minimum or {}
    return [dataclasses.replace(s, help=help.get(s.name, s.help),
                                minimum=minimum.get(s.name, s.minimum)) for s in specs]
