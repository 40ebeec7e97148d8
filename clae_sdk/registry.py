"""The registry: what plugins registered, by kind and name.

Each kind maps to one ``clae_register_<kind>`` hook and to the type its items must have.
Registration happens plugin by plugin, so one broken plugin produces one error line in
``Registry.errors`` and never stops the others.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any

import pluggy

from clae_sdk.errors import UnknownNameError


@dataclass(frozen=True)
class Kind:
    """A kind of registrable thing: its hook, its display name, and the type items must have."""

    name: str
    label: str
    expected: str  # "module:Class" resolved lazily to avoid import cycles
    is_class: bool = False  # items are classes (subclasses of expected), not instances

    @property
    def hook(self) -> str:
        return f"clae_register_{self.name}"

    def expected_type(self) -> type | None:
        module, _, attr = self.expected.partition(":")
        try:
            return getattr(importlib.import_module(module), attr)
        except (ImportError, AttributeError):
            return None


KINDS: dict[str, Kind] = {
    k.name: k
    for k in [
        Kind("behaviors", "behavior", "clae_sdk.behavior:Behavior"),
        Kind("edit_forms", "edit form", "clae_sdk.edits:EditForm"),
        Kind("sae_bases", "SAE basis", "clae_sdk.sae.base:SAEBasis", is_class=True),
        Kind("probe_metrics", "probe metric", "clae_sdk.probe:ProbeMetric"),
        Kind("reward_terms", "reward term", "clae_sdk.rewards:RewardTerm"),
        Kind("intervention_points", "intervention point",
             "clae_sdk.intervention:InterventionPoint"),
        Kind("policies", "policy", "clae_sdk.policies.base:Policy"),
        Kind("scenarios", "scenario", "clae_sdk.sim.scenario:Scenario"),
    ]
}


@dataclass(frozen=True)
class Entry:
    """One registered item and the plugin that registered it."""

    kind: str
    name: str
    item: Any
    plugin: str
    description: str = ""


@dataclass
class Registry:
    """Everything registered by the loaded plugins, plus one error line per failure."""

    entries: dict[str, dict[str, Entry]] = field(default_factory=dict)
    errors: list[str] = field(default_factory=list)

    def get(self, kind: str, name: str) -> Any:
        """The item registered under ``name``; raises ``UnknownNameError`` listing the rest."""
        found = self.entries.get(kind, {}).get(name)
        if found is None:
            raise UnknownNameError(KINDS[kind].label, name, self.names(kind))
        return found.item

    def names(self, kind: str) -> list[str]:
        return sorted(self.entries.get(kind, {}))

    def by_plugin(self, plugin: str) -> list[Entry]:
        return [e for kind in self.entries.values() for e in kind.values() if e.plugin == plugin]

    def collect(self, pm: pluggy.PluginManager) -> None:
        """Call every registration hook of every plugin, one plugin at a time."""
        for kind in KINDS.values():
            self.entries[kind.name] = {}
            for impl in getattr(pm.hook, kind.hook).get_hookimpls():
                register = self._register_callback(kind, impl.plugin_name)
                try:
                    impl.function(register=register)
                except Exception as exc:  # a plugin's bug must not stop the others
                    self.errors.append(
                        f"plugin {impl.plugin_name!r}: {kind.hook} failed: "
                        f"{type(exc).__name__}: {exc}"
                    )

    def _register_callback(self, kind: Kind, plugin: str):
        def register(*, name: str, item: Any, description: str = "") -> None:
            problem = _check_item(kind, name, item)
            if problem:
                self.errors.append(f"plugin {plugin!r}: malformed {kind.label}: {problem}")
                return
            taken = self.entries[kind.name].get(name)
            if taken is not None:
                self.errors.append(
                    f"{kind.label} {name!r} is registered by both {taken.plugin!r} and "
                    f"{plugin!r}; keeping {taken.plugin!r}"
                )
                return
            self.entries[kind.name][name] = Entry(kind.name, name, item, plugin, description)

        return register


def _check_item(kind: Kind, name: Any, item: Any) -> str | None:
    if not isinstance(name, str) or not name.strip():
        return f"name must be a non-empty string, got {name!r}"
    expected = kind.expected_type()
    if expected is None:
        return None
    if kind.is_class:
        ok = isinstance(item, type) and issubclass(item, expected)
        shape = "a subclass of"
    else:
        ok = isinstance(item, expected)
        shape = "an instance of"
    if not ok:
        return f"{name!r} must be {shape} {expected.__name__}, got {item!r}"
    return None
