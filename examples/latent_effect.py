"""How far each SAE latent's offset moves the robots' velocity: a latent set's reach.

From the base policy's own flight (deterministic velocity worlds, noise off), at
``--at`` decisions (0.1 s each) into an episode, every robot holds one latent's offset
at a bound of the affine edit's box (``-0.1`` and ``+0.1``, the other parameters the
identity) for ``--hold`` decisions, and the velocity it then has is compared with the
unedited flight's. Printed per latent: the mean ``|dv|`` per axis over the robots, both
bounds and the start times (m/s). The probe's latents (correlated with the velocity)
come first, then the latents that move each axis most.

    python examples/latent_effect.py                       # the shipped velocity SAE, ~4 min
    python examples/latent_effect.py --at 20 --hold 4 --envs 8
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import torch

from clae_sdk.shipping import shipped_dir
from clae_sdk.sim.params import SimConfig
from clae_sdk.steering.build import build_steering_env, probe_latents
from clae_sdk.steering.env import SteeringEnvConfig

ACTION_REPEAT = 10  # simulator steps per decision, as the shipped velocity runs
EPISODE_DECISIONS = SimConfig().episode_steps // ACTION_REPEAT  # 150 in 15 s
SHIPPED = shipped_dir("velocity") / "clae"


def latent_effect(sae: str | Path, latents: Sequence[int], starts: Sequence[int] = (20, 60),
                  hold: int = 4, envs: int = 16, seed: int = 7) -> torch.Tensor:
    """``[len(latents), 3]`` mean ``|dv|`` per axis (m/s) after holding each latent's offset
    at either bound of the affine box for ``hold`` decisions, from every start decision in
    ``starts`` of the base policy's flight (module doc)."""
    config = SteeringEnvConfig(num_envs=envs, noise=False, splice="error_preserving",
                               action_repeat=ACTION_REPEAT)
    env = build_steering_env(sae, list(latents), "velocity", "affine", config=config)
    k = len(latents)
    unedited = env.identity.expand(env.num_agents, -1).clone()
    effect = torch.zeros(k, 3)
    for start in starts:
        env.reset(seed=seed)
        for _ in range(start):
            env.step(unedited)
        snapshot = env.state_dict()
        reference = _velocity_after(env, snapshot, unedited, hold)
        for i in range(k):
            for bound in (env.action_low[k + i], env.action_high[k + i]):
                params = unedited.clone()
                params[:, k + i] = bound
                moved = (_velocity_after(env, snapshot, params, hold) - reference).abs()
                effect[i] += moved.mean(0).cpu() / (2 * len(starts))
    return effect


def _velocity_after(env: Any, snapshot: dict[str, Any], params: torch.Tensor,
                    hold: int) -> torch.Tensor:
    """``[robots, 3]`` velocities after ``hold`` decisions of ``params`` from ``snapshot``."""
    env.load_state_dict(snapshot)
    for _ in range(hold):
        env.step(params)
    return env.sim.state.vel.reshape(-1, 3).clone()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sae", type=Path, default=SHIPPED / "sae")
    parser.add_argument("--probe", type=Path, default=SHIPPED / "probe.json",
                        help="probe result whose latents are listed first")
    parser.add_argument("--at", type=int, nargs="+", default=[20, 60],
                        help="decisions (0.1 s) into the episode the offsets start at")
    parser.add_argument("--hold", type=int, default=4, help="decisions each offset is held")
    parser.add_argument("--envs", type=int, default=16)
    parser.add_argument("--top", type=int, default=8, help="latents listed per axis")
    args = parser.parse_args()
    if args.hold < 1 or args.envs < 1 or any(t < 0 for t in args.at):
        parser.error(f"--hold and --envs must be >= 1 and --at >= 0, got --hold {args.hold}, "
                     f"--envs {args.envs}, --at {' '.join(map(str, args.at))}")
    if max(args.at) + args.hold >= EPISODE_DECISIONS:
        parser.error(f"--at {max(args.at)} plus --hold {args.hold} decisions reach the end of "
                     f"the episode ({EPISODE_DECISIONS} decisions)")
    from clae_sdk.sae.io import load_sae

    every = list(range(load_sae(args.sae, "cpu").d_sae))
    effect = latent_effect(args.sae, every, args.at, args.hold, args.envs)
    probe = probe_latents(args.probe)
    print(f"mean |dv| (m/s) after {args.hold / 10:g} s of an offset at +-0.1, from "
          f"{', '.join(f'{t / 10:g} s' for t in args.at)} into {args.envs} episodes")
    print(f"{'latent':>8}{'x':>8}{'y':>8}{'z':>8}")
    print(f"probe latents ({args.probe.name}), mean {effect[probe].mean():.3f}")
    for j in probe:
        print(f"{j:>8}" + "".join(f"{float(v):>8.3f}" for v in effect[j]))
    for axis, name in enumerate("xyz"):
        order = torch.argsort(effect[:, axis], descending=True)[:args.top].tolist()
        print(f"most on {name}: " + ", ".join(f"{j} ({float(effect[j, axis]):.3f})"
                                             for j in order))


if __name__ == "__main__":
    main()
