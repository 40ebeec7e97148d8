"""What a feedback controller handed v* itself reaches: a reference for the velocity task.

A custom steering method (any ``SteeringMethod`` runs through ``evaluate_method``) that
uses no policy at all: the expert pilot's cascaded controller, the one the base policy
imitates, is commanded with the velocity behavior's ``v*`` at every step. On the same
deterministic episodes as ``clae eval --behavior velocity`` (noise off, seed 1_000_003,
the same references) it prints that controller's velocity error, CF and SR next to the
base policy's. Like a steering policy, the controller sees ``v*`` now, not its future;
a steered base policy reaches the same motors through the same dynamics.

``--feed-forward TAU`` adds a preview: the controller is commanded ``v* + TAU a_ref``,
with ``a_ref`` the planned trajectory's acceleration (0 after its end, and not passed
through the CBF filter). ``TAU = 1 / 4 s``, the inverse of the controller's velocity
gain, cancels the lag of its proportional loop behind a ramp.

    python examples/velocity_reference_pilot.py                 # 1000 episodes, ~4 min
    python examples/velocity_reference_pilot.py --episodes 64
    python examples/velocity_reference_pilot.py --feed-forward 0.25
    python examples/velocity_reference_pilot.py --gain 1

``--gain K`` raises the feedback instead, still without a preview: the controller is
commanded ``v* + K (v* - v)``, its proportional loop's gain ``1 + K`` times the expert's,
as a steering policy that pushes past ``v*`` by what is still missing would be.
"""

from __future__ import annotations

import argparse
from typing import Any

import torch

from clae_sdk.behavior import Behavior
from clae_sdk.device import resolve_device
from clae_sdk.errors import ClaeError
from clae_sdk.policies.expert import ExpertPilot
from clae_sdk.policies.loading import load_policy_spec
from clae_sdk.steering.evaluate import evaluate_method, resolve_behavior
from clae_sdk.steering.methods import BaseMethod, SteeringMethod

COLUMNS = ("velocity_error", "velocity_error_x", "velocity_error_y", "velocity_error_z",
           "collision_free_rate", "success_rate")


class ReferencePilot(SteeringMethod):
    """No policy: the expert's cascaded controller flies the behavior's ``v*`` (plus
    ``feed_forward`` seconds of the planned trajectory's acceleration, and ``gain`` times
    the velocity still missing, where set)."""

    name = "reference-pilot"

    def __init__(self, feed_forward: float = 0.0, gain: float = 0.0) -> None:
        self.pilot = ExpertPilot()
        self.behavior: Any = None
        self.feed_forward, self.gain = feed_forward, gain

    def start(self, sim: Any, behavior: Behavior, context: Any) -> None:
        if not hasattr(behavior, "reference_velocity"):
            raise ClaeError(f"the reference pilot flies a behavior's reference_velocity; "
                            f"behavior {behavior.name!r} has none")
        self.behavior = behavior
        self.pilot.to(sim.state.pos.device)

    def actions(self, obs: torch.Tensor, state: Any, context: Any) -> torch.Tensor:
        v_des = self.behavior.reference_velocity(state, context)
        if self.feed_forward:
            v_des = v_des + self.feed_forward * context.plan.acceleration(state.time, v_des)
        if self.gain:
            v_des = v_des + self.gain * (v_des - state.vel)
        return self.pilot.track(obs, v_des)


def compare(episodes: int, device: str = "cpu", feed_forward: float = 0.0, gain: float = 0.0,
            **settings: Any) -> dict[str, dict[str, float]]:
    """The base policy's and the reference pilot's metrics on the same ``episodes``
    (``settings``: more arguments of ``evaluate_method``, e.g. ``batch``)."""
    behavior = resolve_behavior("velocity")
    base = BaseMethod(load_policy_spec("base", device))
    return {method.name: evaluate_method(method, behavior, episodes, device=device,
                                         **settings)
            for method in (base, ReferencePilot(feed_forward, gain))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=1000)
    parser.add_argument("--device", default="cpu", help="cpu, cuda or auto")
    parser.add_argument("--feed-forward", type=float, default=0.0, metavar="TAU",
                        help="seconds of the planned acceleration added to v* (default 0)")
    parser.add_argument("--gain", type=float, default=0.0, metavar="K",
                        help="command v* + K (v* - v): more feedback, no preview (default 0)")
    args = parser.parse_args()
    results = compare(args.episodes, str(resolve_device(args.device)), args.feed_forward,
                      args.gain)
    print(f"velocity behavior, {args.episodes} evaluation episodes"
          + (f", feed-forward {args.feed_forward} s" if args.feed_forward else "")
          + (f", gain {args.gain}" if args.gain else ""))
    print(f"{'method':<16}" + "".join(f"{c:>21}" for c in COLUMNS))
    for name, metrics in results.items():
        print(f"{name:<16}" + "".join(f"{metrics[c]:>21.4f}" for c in COLUMNS))


if __name__ == "__main__":
    main()
