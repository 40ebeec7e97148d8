"""How much of its edit box a trained CLAE steering policy uses.

Evaluates a closed-loop steering run (default: the shipped velocity policy) on the first
deterministic evaluation episodes of its behavior, records every edit it decides, and
prints per edited latent the mean gain, the mean |offset| and the shares of decisions at
the low and at the high bound of the edit form's box (within 1 % of its width). A policy
whose edits sit at the bounds is held back by the box; one well inside it is not.

    python examples/edit_range.py                                   # velocity, 32 episodes
    python examples/edit_range.py --behavior stealth
    python examples/edit_range.py --behavior velocity --run runs/my_run/steer --episodes 8
    python examples/edit_range.py --scale 2 --episodes 64

``--scale S`` flies every decided edit ``S`` times as far from the identity edit (clamped
to the box): whether the policy would track better with larger edits of the same shape.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import torch

from clae_sdk.errors import ClaeError
from clae_sdk.steering.env import SteeringObservation
from clae_sdk.steering.evaluate import evaluate_method, resolve_behavior
from clae_sdk.steering.method_specs import MethodSpec, build_method, spec_from_run
from clae_sdk.steering.methods import ClosedLoopMethod, SteeringMethod

AT_BOUND = 0.01  # a share of the box's width


class RecordedEdits(SteeringMethod):
    """``method`` as it is, keeping each edit it decides (one row per robot and decision)."""

    def __init__(self, method: ClosedLoopMethod) -> None:
        self.method, self.name = method, method.name
        self.edits: list[torch.Tensor] = []

    def start(self, sim: Any, behavior: Any, context: Any) -> None:
        self.method.start(sim, behavior, context)

    def actions(self, obs: torch.Tensor, state: Any, context: Any) -> torch.Tensor:
        before = self.method.held
        actions = self.method.actions(obs, state, context)
        held = self.method.held
        if held is not None and held is not before:  # a new decision, not a held one
            self.edits.append(held.reshape(-1, held.shape[-1]).cpu())
        return actions

    def config(self) -> dict[str, Any]:
        return self.method.config()


class ScaledActor:
    """A steering policy whose edits are ``scale`` times as far from the identity edit of
    ``box`` (its :class:`SteeringObservation`) as ``actor``'s, clamped to the box."""

    def __init__(self, actor: Any, box: SteeringObservation, scale: float) -> None:
        self.actor, self.box, self.scale = actor, box, scale

    def act(self, obs: torch.Tensor, deterministic: bool = True) -> torch.Tensor:
        params, box = self.actor.act(obs, deterministic=deterministic), self.box
        return (box.identity + self.scale * (params - box.identity)).clamp(box.low, box.high)


def edit_range(behavior_name: str, run: Path, episodes: int, scale: float = 1.0,
               **settings: Any) -> dict[str, Any]:
    """The run's metrics on ``episodes`` episodes and, per latent, how its edits use the box:
    ``latents``, ``mean`` [P] (each parameter's mean), ``mean_abs`` [P], ``at_low`` and
    ``at_high`` [P] (the shares of decisions within ``AT_BOUND`` of the box's width of its
    low and of its high bound); ``scale``: the edits flown ``scale`` times as far from
    the identity (:class:`ScaledActor`)."""
    behavior = resolve_behavior(behavior_name)
    spec = spec_from_run(MethodSpec(method="clae"), run, behavior_name)
    method, _ = build_method(spec, behavior)
    if not isinstance(method, ClosedLoopMethod):
        raise ClaeError(f"{run} is not a closed-loop steering run")
    if scale != 1.0:
        method.actor = ScaledActor(method.actor, method.observation, scale)
    recorded = RecordedEdits(method)
    metrics = evaluate_method(recorded, behavior, episodes, **settings)
    edits = torch.cat(recorded.edits)
    low, high = method.form.bounds(len(method.target.latents))
    near = AT_BOUND * (high - low)
    return {"metrics": metrics, "latents": [int(j) for j in method.target.latents],
            "mean": edits.mean(0), "mean_abs": edits.abs().mean(0),
            "at_low": (edits <= low + near).float().mean(0),
            "at_high": (edits >= high - near).float().mean(0),
            "low": low, "high": high, "decisions": edits.shape[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--behavior", default="velocity")
    parser.add_argument("--run", type=Path, default=None,
                        help="steering run directory (default: the shipped clae policy's)")
    parser.add_argument("--episodes", type=int, default=32)
    parser.add_argument("--scale", type=float, default=1.0,
                        help="fly the edits this many times as far from the identity")
    args = parser.parse_args()
    run = args.run or Path(__file__).resolve().parents[1] / (
        f"clae_sdk/artifacts/{args.behavior}/clae/steer")
    out = edit_range(args.behavior, run, args.episodes, args.scale)
    k = len(out["latents"])
    print(f"{args.behavior}, {run}: {out['decisions']} decisions on {args.episodes} episodes; "
          f"box gains [{float(out['low'][0]):g}, {float(out['high'][0]):g}]"
          + (f", offsets [{float(out['low'][k]):g}, {float(out['high'][k]):g}]"
             if out["low"].numel() > k else "")
          + (f", edits scaled by {args.scale:g}" if args.scale != 1.0 else ""))
    print(", ".join(f"{name} {value:.4g}" for name, value in out["metrics"].items()))
    offsets = out["low"].numel() > k
    print(f"{'latent':>8}{'mean gain':>11}{'at low':>9}{'at high':>9}"
          + (f"{'mean |offset|':>15}{'at low':>9}{'at high':>9}" if offsets else ""))
    for i, j in enumerate(out["latents"]):
        row = f"{j:>8}{float(out['mean'][i]):>11.3f}" + _shares(out, i)
        if offsets:
            row += f"{float(out['mean_abs'][k + i]):>15.4f}" + _shares(out, k + i)
        print(row)


def _shares(out: dict[str, Any], i: int) -> str:
    return f"{float(out['at_low'][i]):>9.1%}{float(out['at_high'][i]):>9.1%}"


if __name__ == "__main__":
    main()
