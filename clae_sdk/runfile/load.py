"""Loading a run file: parse the TOML, check every section, field, type and name, and fill
in the defaults, all before any work starts.

Every problem is one :class:`~clae_sdk.errors.RunFileError` naming the file, the
``section.field`` and what is accepted. Defaults that depend on other fields are resolved
here: ``run.name`` (the file's stem), ``run.out`` (``runs/NAME``), ``probe.metrics`` (the
behavior's ``probe_metrics``), ``steer.scenario`` and ``eval.scenario`` (the behavior's).
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from clae_sdk.errors import ClaeError, RunFileError
from clae_sdk.runfile.checks import check_config
from clae_sdk.runfile.config import SECTION_CLASSES, RunConfig
from clae_sdk.runfile.fields import FieldSpec
from clae_sdk.runfile.quick import apply_quick
from clae_sdk.runfile.schema import SECTIONS, SectionSpec, basis_fields
from clae_sdk.runfile.task_weights import task_weight_fields
from clae_sdk.runfile.values import check_value


def read_toml(path: str | Path) -> dict[str, Any]:
    """The parsed file; a missing file or bad TOML is one error naming the file."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ClaeError(f"{path}: run file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ClaeError(f"{path}: cannot read the run file ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ClaeError(f"{path}: not valid TOML ({exc})") from None


def apply_overrides(raw: dict[str, Any], overrides: list[str], source: str
                    ) -> dict[str, Any]:
    """``raw`` with each ``SECTION.FIELD=VALUE`` of ``overrides`` set (``VALUE`` read as a
    TOML value, or as a string where it is none: ``steer.head=gaussian``); the result is
    checked like the file itself."""
    merged = {name: dict(value) if isinstance(value, dict) else value
              for name, value in raw.items()}
    for override in overrides:
        key, sep, text = override.partition("=")
        parts = key.strip().split(".")
        if not sep or len(parts) < 2 or not all(parts):
            raise RunFileError(source, f"--set {override!r}", "expected SECTION.FIELD=VALUE, "
                               "e.g. steer.total_steps=8192")
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()
        table = merged
        for part in parts[:-1]:
            inner = table.get(part, {})
            if not isinstance(inner, dict):
                raise RunFileError(source, key, f"is a value, not a section (--set {override!r})")
            table[part] = table = dict(inner)
        table[parts[-1]] = value
    return merged


def _tables(raw: dict[str, Any], source: str) -> dict[str, dict[str, Any]]:
    accepted = ", ".join(SECTIONS)
    for name, value in raw.items():
        if not isinstance(value, dict):
            raise RunFileError(source, name, f"a value outside any section; every field "
                               f"must be in one of the sections {accepted}")
        if name not in SECTIONS:
            raise RunFileError(source, f"[{name}]", f"unknown section; accepted: {accepted}")
    return {name: dict(raw.get(name, {})) for name in SECTIONS}


def dynamic_fields(behavior: Any, architecture: str) -> dict[str, list[FieldSpec]]:
    """The fields of SAE basis ``architecture`` and ``behavior``'s task weights, by
    dynamic-dict name."""
    return {"basis": basis_fields(architecture), "task_weights": task_weight_fields(behavior)}


def _registered(source: str, section: str, name: str, kind: str, value: Any
                ) -> tuple[Any, str]:
    """A field the other fields depend on (``steer.behavior``, ``sae.architecture``),
    checked first: the registered item it names (or its default names) and the name."""
    from clae_sdk.plugins import get_registry

    value = SECTIONS[section].field(name).default if value is None else value
    try:
        value = check_value(value, str)
        return get_registry().get(kind, value), value
    except ClaeError as exc:
        raise RunFileError(source, f"{section}.{name}", str(exc)) from None


def _check_field(source: str, section: str, spec: FieldSpec, value: Any) -> Any:
    key = f"{section}.{spec.name}"
    try:
        value = check_value(value, spec.kind)
    except ClaeError as exc:
        raise RunFileError(source, key, str(exc)) from None
    if spec.minimum is not None and value < spec.minimum:
        raise RunFileError(source, key, f"must be >= {spec.minimum:g}, got {value!r}")
    return value


def _section_values(source: str, spec: SectionSpec, table: dict[str, Any],
                    dynamic: list[FieldSpec]) -> dict[str, Any]:
    """Every field of one section: the file's value (checked) or the default."""
    known = {f.name: f for f in spec.fields}
    extra = {f.name: f for f in dynamic}
    clash = sorted(set(known) & set(extra))
    if clash:
        raise RunFileError(source, f"{spec.name}.{clash[0]}", "a field of the section and of "
                           f"its {spec.dynamic} at once; rename one of them")
    for key in table:
        if key not in known and key not in extra:
            accepted = ", ".join([*known, *extra])
            raise RunFileError(source, f"{spec.name}.{key}", f"unknown field; accepted: "
                               f"{accepted}")
    values = {name: (_check_field(source, spec.name, f, table[name]) if name in table
                     else f.default) for name, f in known.items()}
    if spec.dynamic:
        values[spec.dynamic] = {name: (_check_field(source, spec.name, f, table[name])
                                       if name in table else f.default)
                                for name, f in extra.items()}
    return values


def _resolve(values: dict[str, dict[str, Any]], behavior: Any, source: str,
             out: str | Path | None) -> None:
    run, steer = values["run"], values["steer"]
    run["name"] = run["name"] or Path(source).stem
    if out is not None:
        run["out"] = str(out)
    run["out"] = run["out"] or f"runs/{run['name']}"
    values["probe"]["metrics"] = values["probe"]["metrics"] or list(behavior.probe_metrics)
    steer["scenario"] = steer["scenario"] or behavior.scenario
    values["eval"]["scenario"] = values["eval"]["scenario"] or behavior.scenario


def build_run_config(raw: dict[str, Any], source: str, out: str | Path | None = None,
                     quick: bool = False) -> RunConfig:
    """The checked, resolved config of a parsed run file (``out`` overrides ``run.out``;
    ``quick`` scales every budget down, see :mod:`clae_sdk.runfile.quick`)."""
    tables = _tables(raw, source)
    behavior, behavior_name = _registered(source, "steer", "behavior", "behaviors",
                                          tables["steer"].get("behavior"))
    _, architecture = _registered(source, "sae", "architecture", "sae_bases",
                                  tables["sae"].get("architecture"))
    dynamic = dynamic_fields(behavior, architecture)
    values = {name: _section_values(source, spec, tables[name], dynamic.get(spec.dynamic, []))
              for name, spec in SECTIONS.items()}
    values["steer"]["behavior"], values["sae"]["architecture"] = behavior_name, architecture
    _resolve(values, behavior, source, out)
    if quick:
        apply_quick(values)
    sections = {name: SECTION_CLASSES[name](**values[name]) for name in SECTIONS}
    cfg = RunConfig(**sections, source=source)
    check_config(cfg)
    return cfg


def load_run_config(path: str | Path, out: str | Path | None = None,
                    quick: bool = False, overrides: list[str] | None = None) -> RunConfig:
    """Read, check and resolve the run file at ``path`` with ``overrides``
    (``SECTION.FIELD=VALUE``, :func:`apply_overrides`; see :func:`build_run_config`)."""
    raw = apply_overrides(read_toml(path), overrides or [], str(path))
    return build_run_config(raw, str(path), out, quick)
