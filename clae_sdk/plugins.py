"""The plugin manager: entry-point loading, ``CLAE_PLUGINS`` filtering, the registry.

Built-in behaviors, edit forms, SAE bases and scenarios are plugins like any other:
separate distributions under ``plugins/`` that declare ``[project.entry-points.clae]``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from importlib import metadata
from typing import Any

import pluggy

from clae_sdk import hookspecs
from clae_sdk.errors import PLUGIN_FILTER
from clae_sdk.registry import Registry

ENTRY_POINT_GROUP = hookspecs.PROJECT
ENV_VAR = PLUGIN_FILTER

pm = pluggy.PluginManager(hookspecs.PROJECT)
pm.add_hookspecs(hookspecs)

_state: dict[str, Any] = {"loaded": False, "errors": [], "registry": None, "versions": {}}


def _allowed() -> set[str] | None:
    value = os.environ.get(ENV_VAR)
    if value is None:
        return None
    return {name.strip() for name in value.split(",") if name.strip()}


def _spec_problems(plugin: object) -> list[str]:
    """Hook implementations of ``plugin`` that match no hook specification."""
    specs = {name for name in dir(hookspecs) if name.startswith("clae_")}
    impls = [name for name in dir(plugin) if name.startswith("clae_")]
    return [name for name in impls if name not in specs]


def load_plugins() -> None:
    """Load the ``clae`` entry points once; a failing plugin becomes one error line."""
    if _state["loaded"]:
        return
    _state["loaded"] = True
    allowed = _allowed()
    installed: set[str] = set()
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        dist = ep.dist.name if ep.dist else ep.name
        installed |= {ep.name, dist}
        if allowed is not None and ep.name not in allowed and dist not in allowed:
            continue
        if pm.get_plugin(ep.name) is not None or pm.is_blocked(ep.name):
            continue
        try:
            module = ep.load()
            unknown = _spec_problems(module)
            if unknown:
                raise ValueError(f"unknown hook(s) {', '.join(unknown)}")
            pm.register(module, name=ep.name)
            _state["versions"][ep.name] = ep.dist.version if ep.dist else "-"
        except Exception as exc:
            _state["errors"].append(
                f"plugin {ep.name!r} ({dist}): failed to load: {type(exc).__name__}: {exc}"
            )
    unmatched = sorted((allowed or set()) - installed)
    if unmatched:
        _state["errors"].append(
            f"{ENV_VAR}={os.environ[ENV_VAR]!r}: {', '.join(unmatched)} match(es) no installed "
            f"plugin; installed: {', '.join(sorted(installed))}")
    _state["registry"] = None


def register_plugin(plugin: object, name: str) -> None:
    """Register an in-process plugin object (tests, notebooks); refreshes the registry."""
    load_plugins()
    unknown = _spec_problems(plugin)
    if unknown:
        raise ValueError(f"plugin {name!r}: unknown hook(s) {', '.join(unknown)}")
    pm.register(plugin, name=name)
    _state["registry"] = None


def unregister_plugin(name: str) -> None:
    """Remove a plugin registered with ``register_plugin``; refreshes the registry."""
    if pm.get_plugin(name) is not None:
        pm.unregister(name=name)
    _state["registry"] = None


def get_registry() -> Registry:
    """The registry of every loaded plugin (built on first use, rebuilt after changes)."""
    load_plugins()
    if _state["registry"] is None:
        registry = Registry(errors=list(_state["errors"]))
        registry.collect(pm)
        _state["registry"] = registry
    return _state["registry"]


def get(kind: str, name: str) -> Any:
    """Shortcut for ``get_registry().get(kind, name)``."""
    return get_registry().get(kind, name)


@dataclass(frozen=True)
class PluginInfo:
    """What ``clae plugins`` shows for one plugin."""

    name: str
    version: str
    hooks: list[str]
    registered: list[str]


def list_plugins() -> list[PluginInfo]:
    """Name, version, hooks and registrations of every loaded plugin."""
    registry = get_registry()
    infos = []
    for name, plugin in sorted(pm.list_name_plugin(), key=lambda pair: str(pair[0])):
        hooks = sorted(caller.name for caller in pm.get_hookcallers(plugin) or [])
        registered = [f"{e.kind}:{e.name}" for e in registry.by_plugin(name)]
        version = _state["versions"].get(name) or getattr(plugin, "__version__", "-")
        infos.append(PluginInfo(str(name), version, hooks, sorted(registered)))
    return infos
