"""Edits fitted at every decision to a teacher's thrusts: whether edits that do the task exist.

A custom steering method (any ``SteeringMethod`` runs through ``evaluate_method``) that
uses no steering policy: at each decision (every ``action_repeat`` steps, as the shipped
policies) it fits the shipped run's edit (its SAE, latents, edit form and box) by
:func:`~clae_sdk.steering.distill.fit_edit` so that the edited base policy's thrusts at
that step come closest to the behavior's teacher (``teacher_thrusts``; velocity: the
expert pilot's controller flying ``v* + K (v* - v)``; formation: the expert's field nudged
toward the squares; stealth: the expert's field routed round the cameras' zones), then
holds it. Like a steering policy it sees the present only, no
preview of the reference. It prints the behavior's metrics, CF and SR next to the base
policy's on the same deterministic episodes as ``clae eval``.

    python examples/fitted_edit_pilot.py                     # velocity, 1000 episodes, ~25 min
    python examples/fitted_edit_pilot.py --episodes 64 --gain 0.5 --iters 30
    python examples/fitted_edit_pilot.py --behavior formation --episodes 32
    python examples/fitted_edit_pilot.py --behavior stealth --episodes 64
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import torch

from clae_sdk.device import resolve_device
from clae_sdk.errors import ClaeError
from clae_sdk.metrics import GENERAL_METRICS
from clae_sdk.policies.loading import load_policy_spec
from clae_sdk.runfile.task_weights import with_task_weights
from clae_sdk.shipping import shipped_steer_run
from clae_sdk.steering.distill import fit_edit
from clae_sdk.steering.evaluate import evaluate_method, resolve_behavior
from clae_sdk.steering.method_specs import MethodSpec, build_method, spec_from_run
from clae_sdk.steering.methods import BaseMethod, ClosedLoopMethod, SteeringMethod

SHOWN = ("collision_free_rate", "success_rate")


class FittedEditPilot(SteeringMethod):
    """The edits of ``shipped`` (a closed-loop method: its SAE, latents and box), fitted to
    the behavior's teacher thrusts every ``action_repeat`` steps and held in between."""

    name = "fitted-edit"

    def __init__(self, shipped: ClosedLoopMethod, iters: int, lr: float) -> None:
        self.box, self.iters, self.lr = shipped.observation, iters, lr
        self.action_repeat = shipped.action_repeat
        self.behavior: Any = None
        self.held: torch.Tensor | None = None
        self.tick = 0
        self.fit_errors: list[float] = []

    def start(self, sim: Any, behavior: Any, context: Any) -> None:
        if not hasattr(behavior, "teacher_thrusts"):
            raise ClaeError(f"the fitted-edit pilot fits a behavior's teacher_thrusts; "
                            f"behavior {behavior.name!r} has none")
        self.behavior, self.held, self.tick = behavior, None, 0

    def actions(self, obs: torch.Tensor, state: Any, context: Any) -> torch.Tensor:
        if self.tick % self.action_repeat == 0:
            thrusts = self.behavior.teacher_thrusts(state, obs, context)
            self.held, error = fit_edit(self.box, obs, thrusts, self.iters, self.lr)
            self.fit_errors.append(float(error.mean()))
        self.tick += 1
        return self.box.thrusts(obs, self.held)


def compare(episodes: int, gain: float | None = None, iters: int = 60, lr: float = 0.02,
            run: Path | None = None, device: str = "cpu", behavior: str = "velocity",
            **settings: Any) -> dict[str, dict[str, float]]:
    """The base policy's and the fitted-edit pilot's metrics on the same ``episodes`` of
    ``behavior`` (``settings``: more arguments of ``evaluate_method``, e.g. ``batch``), and
    the pilot's mean squared thrust distance to its teacher after the fits (``fit_error``);
    ``gain``: the behavior's ``teacher_gain`` (``None``: its default); ``run``: the steering
    run whose edit box is fitted (default: the shipped ``clae`` one)."""
    run = run or shipped_steer_run(behavior, "clae")
    taught = resolve_behavior(behavior)
    if gain is not None:
        if not hasattr(getattr(taught, "config", None), "teacher_gain"):
            raise ClaeError(f"--gain sets a behavior's teacher_gain; behavior {behavior!r} "
                            f"has none")
        taught = with_task_weights(taught, {"teacher_gain": gain})
    spec = spec_from_run(MethodSpec(method="clae"), run, behavior)
    shipped, _ = build_method(spec, taught, device)
    if not isinstance(shipped, ClosedLoopMethod):
        raise ClaeError(f"{run} is not a closed-loop steering run")
    pilot = FittedEditPilot(shipped, iters, lr)
    base = BaseMethod(load_policy_spec("base", device))
    out = {method.name: evaluate_method(method, taught, episodes, device=device, **settings)
           for method in (base, pilot)}
    out[pilot.name]["fit_error"] = sum(pilot.fit_errors) / len(pilot.fit_errors)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--behavior", default="velocity",
                        help="a behavior with a teacher: velocity, formation or stealth")
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--gain", type=float, default=None, metavar="K",
                        help="the behavior's teacher_gain (velocity: the teacher flies "
                             "v* + K (v* - v); default: the behavior's own)")
    parser.add_argument("--iters", type=int, default=60, help="Adam steps per fit (60)")
    parser.add_argument("--lr", type=float, default=0.02, help="their learning rate (0.02)")
    parser.add_argument("--run", type=Path, default=None,
                        help="steering run whose edit box is fitted (default: shipped)")
    parser.add_argument("--device", default="cpu", help="cpu, cuda or auto")
    args = parser.parse_args()
    if args.episodes < 1 or args.iters < 1 or args.lr <= 0:
        parser.error("--episodes and --iters must be >= 1 and --lr > 0")
    results = compare(args.episodes, args.gain, args.iters, args.lr, args.run,
                      str(resolve_device(args.device)), args.behavior)
    gain = "its default" if args.gain is None else args.gain
    print(f"{args.behavior} behavior, {args.episodes} evaluation episodes, teacher gain "
          f"{gain}, {args.iters} Adam steps per fit; mean squared thrust distance after the "
          f"fits {results['fitted-edit']['fit_error']:.4f}")
    base = results["base"]
    columns = [c for c in base if c not in GENERAL_METRICS] + list(SHOWN)
    print(f"{'method':<16}" + "".join(f"{c:>21}" for c in columns))
    for name, metrics in results.items():
        print(f"{name:<16}" + "".join(f"{metrics[c]:>21.4f}" for c in columns))


if __name__ == "__main__":
    main()
