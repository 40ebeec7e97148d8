"""A behavior's task reward weights and teacher gains, settable from a run file's
``[steer]`` section.

A behavior exposes them through its ``config`` dataclass: the fields named in its
``task_weights`` attribute (a tuple of names) if it has one, otherwise the numeric fields
whose names start with ``w_`` or ``teacher_`` (velocity: ``w_track``, ``teacher_gain``).
Changing one gives a new behavior with the replaced ``config``: rebuilt as
``type(behavior)(config=...)`` when its constructor takes a ``config``, so whatever it
derives from its config (a teacher's pilot, a reward term) follows, else a copy with the
``config`` attribute replaced. The registered instance is never changed.
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
import typing
from typing import Any

from clae_sdk.behavior import Behavior
from clae_sdk.runfile.fields import FieldSpec, attribute_docs


def task_weight_fields(behavior: Behavior) -> list[FieldSpec]:
    """The task reward weights ``behavior`` exposes, with their current values as defaults."""
    config = getattr(behavior, "config", None)
    if config is None or not dataclasses.is_dataclass(config):
        return []
    hints = typing.get_type_hints(type(config))
    named = getattr(behavior, "task_weights", None)
    docs = attribute_docs(type(config))
    specs = []
    for f in dataclasses.fields(config):
        numeric = hints.get(f.name) in (float, int)
        wanted = f.name in named if named is not None else f.name.startswith(("w_", "teacher_"))
        if numeric and wanted:
            help = docs.get(f.name) or f"task reward weight of the {behavior.name} behavior"
            specs.append(FieldSpec(f.name, float, float(getattr(config, f.name)), help,
                                   f"{type(config).__name__}.{f.name}"))
    return specs


def with_task_weights(behavior: Behavior, weights: dict[str, Any]) -> Behavior:
    """``behavior`` itself when ``weights`` match its config, else a copy that uses them."""
    config = getattr(behavior, "config", None)
    changed = {k: v for k, v in weights.items() if getattr(config, k, None) != v}
    if not changed:
        return behavior
    replaced = dataclasses.replace(config, **changed)
    if "config" in inspect.signature(type(behavior)).parameters:
        return type(behavior)(config=replaced)
    custom = copy.copy(behavior)
    custom.config = replaced
    return custom
