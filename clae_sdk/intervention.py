"""Intervention points: split any torch policy at one module, ``x = F(o)``, ``u = G(x)``.

An ``InterventionPoint`` names a submodule by a dotted path (``encoder.fused``,
``layers[2]``, ``blocks.0.mlp``) and a side (the module's ``output`` or its first
``input``). It reads the activation there and runs the rest of the policy with a
replacement. Hooks live only inside a ``with`` block and are removed on exceptions too.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import torch
from torch import nn

from clae_sdk.errors import ClaeError

Edit = Callable[[torch.Tensor], torch.Tensor | None]
_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*|\d+)|\[(-?\d+)\]|\.")


class _StopForward(Exception):
    """Raised inside a hook to skip the rest of the forward pass after a read."""


def _path_parts(path: str) -> list[str]:
    parts, pos = [], 0
    while pos < len(path):
        match = _TOKEN.match(path, pos)
        if match is None:
            raise ClaeError(f"bad module path {path!r} at position {pos}")
        name, index = match.groups()
        if name is not None or index is not None:
            parts.append(name if name is not None else index)
        pos = match.end()
    if not parts:
        raise ClaeError("empty module path")
    return parts


@dataclass(frozen=True)
class InterventionPoint:
    """Where an edit happens: a submodule path and which side of it is edited.

    Plugin authors register instances for the policies they ship
    (``register(name="fused", item=InterventionPoint("fused"))``). Any torch module works;
    leading batch dimensions (envs x robots) pass through untouched.
    """

    path: str
    side: Literal["output", "input"] = "output"

    def __post_init__(self) -> None:
        if self.side not in ("output", "input"):
            raise ClaeError(f"intervention side must be 'output' or 'input', got {self.side!r}")
        _path_parts(self.path)

    def resolve(self, model: nn.Module) -> nn.Module:
        """The submodule this point names; the error lists the children that exist."""
        module = model
        for part in _path_parts(self.path):
            children = dict(module.named_children())
            if part in children:
                module = children[part]
            elif part.lstrip("-").isdigit() and isinstance(module, (nn.Sequential, nn.ModuleList)):
                module = module[int(part)]
            else:
                raise ClaeError(
                    f"module path {self.path!r}: no submodule {part!r} in "
                    f"{type(module).__name__}; children: {', '.join(children) or '(none)'}"
                )
        return module

    @contextmanager
    def hooked(self, model: nn.Module, edit: Edit) -> Iterator[None]:
        """Apply ``edit(x) -> x'`` (or ``None`` for no change) on every forward pass."""
        module = self.resolve(model)
        if self.side == "output":

            def hook(_mod: nn.Module, _args: Any, output: torch.Tensor) -> Any:
                return _checked(output, edit(output))

            handle = module.register_forward_hook(hook)
        else:

            def hook(_mod: nn.Module, args: tuple) -> Any:
                new = _checked(args[0], edit(args[0]))
                return None if new is None else (new, *args[1:])

            handle = module.register_forward_pre_hook(hook)
        try:
            yield
        finally:
            handle.remove()

    def read(self, model: nn.Module, *inputs: Any, **kwargs: Any) -> torch.Tensor:
        """``x = F(o)``: the activation at this point (the rest of the pass is skipped)."""
        seen: list[torch.Tensor] = []

        def capture(x: torch.Tensor) -> None:
            seen.append(x)
            raise _StopForward

        with self.hooked(model, capture):
            try:
                model(*inputs, **kwargs)
            except _StopForward:
                pass
        if not seen:
            raise ClaeError(f"module {self.path!r} was not called during the forward pass")
        return seen[0]

    def run(self, model: nn.Module, edit: Edit | torch.Tensor, *inputs: Any, **kwargs: Any) -> Any:
        """``u = G(x')``: the policy output with the activation replaced (tensor or function)."""
        fn: Edit = (lambda _x: edit) if isinstance(edit, torch.Tensor) else edit
        with self.hooked(model, fn):
            return model(*inputs, **kwargs)


def _checked(x: torch.Tensor, new: torch.Tensor | None) -> torch.Tensor | None:
    if new is not None and new.shape != x.shape:
        raise ClaeError(
            f"edited activation has shape {tuple(new.shape)}, expected {tuple(x.shape)}"
        )
    return new


def policy_intervention_point(spec: str) -> tuple[str, InterventionPoint]:
    """The name and registered point of ``--policy spec``: a registered policy's
    ``intervention_point``, or a checkpoint directory's ``config.json`` field of that name."""
    from clae_sdk.plugins import get_registry

    registry = get_registry()
    if spec in registry.names("policies"):
        name = registry.get("policies", spec).intervention_point
        if not name:
            able = [p for p in registry.names("policies")
                    if registry.get("policies", p).intervention_point]
            raise ClaeError(f"--policy {spec!r} has no intervention point to edit; policies "
                            f"with one: {', '.join(able) or '(none registered)'}")
    else:
        config = Path(spec) / "config.json"
        try:
            name = json.loads(config.read_text()).get("intervention_point") or ""
        except (OSError, json.JSONDecodeError, AttributeError) as exc:
            raise ClaeError(f"--policy {spec!r}: cannot read {config} ({exc})") from exc
        if not name:
            raise ClaeError(f"{config}: no 'intervention_point' field")
    return name, registry.get("intervention_points", name)
