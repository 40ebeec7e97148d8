"""``RunConfig``: the dataclass tree of a run file, one frozen dataclass per section.

The section classes are made from :data:`~clae_sdk.runfile.schema.SECTIONS`, so every
field of a stage config is an attribute here (``cfg.steer.total_steps``). ``[sae]`` keeps
the basis fields in ``cfg.sae.basis`` and ``[steer]`` the behavior's task weights in
``cfg.steer.task_weights``; :meth:`RunConfig.tables` flattens them back into their
section, as in the file.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass
from typing import Any

from clae_sdk.runfile.schema import SECTIONS, SectionSpec


def _section_class(spec: SectionSpec) -> type:
    fields: list[tuple[str, Any, Any]] = []
    for f in spec.fields:
        default = (dataclasses.field(default_factory=lambda d=f.default: copy.copy(d))
                   if isinstance(f.default, list) else dataclasses.field(default=f.default))
        fields.append((f.name, f.kind, default))
    if spec.dynamic:
        fields.append((spec.dynamic, dict[str, Any], dataclasses.field(default_factory=dict)))
    cls = dataclasses.make_dataclass(f"{spec.name.title()}Section", fields, frozen=True)
    cls.__module__ = __name__
    cls.__doc__ = f"The ``[{spec.name}]`` section: {spec.help}."
    return cls


SECTION_CLASSES: dict[str, type] = {name: _section_class(spec) for name, spec in SECTIONS.items()}
RunSection = SECTION_CLASSES["run"]
PolicySection = SECTION_CLASSES["policy"]
CollectSection = SECTION_CLASSES["collect"]
SaeSection = SECTION_CLASSES["sae"]
ProbeSection = SECTION_CLASSES["probe"]
SteerSection = SECTION_CLASSES["steer"]
EvalSection = SECTION_CLASSES["eval"]


@dataclass(frozen=True)
class RunConfig:
    """A resolved run file (every default filled in); ``source`` is the file it came from."""

    run: RunSection
    policy: PolicySection
    collect: CollectSection
    sae: SaeSection
    probe: ProbeSection
    steer: SteerSection
    eval: EvalSection
    source: str = "<run file>"

    def section(self, name: str) -> Any:
        return getattr(self, name)

    def tables(self) -> dict[str, dict[str, Any]]:
        """``{section: {field: value}}`` in file order, dynamic fields in their section."""
        out: dict[str, dict[str, Any]] = {}
        for name, spec in SECTIONS.items():
            values = self.section(name)
            table: dict[str, Any] = {}
            for f in spec.fields:
                table[f.name] = getattr(values, f.name)
                if spec.dynamic and f.name == spec.dynamic_after:
                    table.update(getattr(values, spec.dynamic))
            out[name] = table
        return out


def pick(cls: type, section: Any, **overrides: Any) -> Any:
    """An instance of stage config ``cls`` from the section's fields of the same names."""
    names = {f.name for f in dataclasses.fields(cls)}
    values = {n: getattr(section, n) for n in names if hasattr(section, n)}
    return cls(**{**values, **overrides})
