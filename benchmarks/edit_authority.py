"""How far the velocity edits can move the base policy: an open-loop optimum, no policy.

Builds the shipped velocity CLAE steering env (SAE, latents, affine edit, error-preserving
splice, edits held 10 steps; noise off), and for every 1 s chunk of an episode optimises
that chunk's 10 edits of every robot directly (free parameters through a sigmoid into the
edit box, Adam, the chunk's mean ``|v - v*|`` as the loss, gradients through the
simulator), keeps the best, and moves on. Prints the base policy's and the optimised
velocity error of the episode (docs/results.md, "Warm start: velocity"). It is a
diagnostic of the edit's reach, not a method: it knows the future reference and the model.

    python benchmarks/edit_authority.py [--envs 2] [--iters 10] [--seed 5] [--chunks N]

``--chunks N`` optimises only the first N chunks (the printed errors are theirs); each
chunk's line also gives the best loss found after 0, 10, 30, 100, ... Adam steps, which
shows whether more steps would have found more.
"""

from __future__ import annotations

import argparse
import time

import torch

from clae_sdk.steering.build import build_steering_env, probe_latents
from clae_sdk.steering.env import SteeringEnvConfig

SHIPPED = "clae_sdk/artifacts/velocity/clae"
CHUNK = 10  # decisions (1 s) optimised together
MILESTONES = (10, 30, 100, 300, 1000)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", type=int, default=2)
    parser.add_argument("--iters", type=int, default=10, help="Adam steps per chunk")
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--chunks", type=int, default=None, help="optimise the first N only")
    args = parser.parse_args()
    cfg = SteeringEnvConfig(num_envs=args.envs, noise=False, splice="error_preserving",
                            action_repeat=10, seed=args.seed)
    env = build_steering_env(f"{SHIPPED}/sae", probe_latents(f"{SHIPPED}/probe.json"),
                             "velocity", "affine", config=cfg)
    env.reset(seed=args.seed)
    sim, low, high = env.sim, env.action_low, env.action_high
    repeat, shape = cfg.action_repeat, (args.envs, cfg.num_drones, env.num_params)
    start = torch.logit(((env.identity - low) / (high - low)).clamp(1e-3, 1 - 1e-3))

    def rollout(logits: torch.Tensor) -> torch.Tensor:
        errors = []
        for unit in torch.sigmoid(logits):
            params = low + unit * (high - low)
            for _ in range(repeat):
                sim.step(env.steer_step(sim.obs, params))
                state = sim.state
                errors.append((state.vel - env.behavior.reference_velocity(state, env.context))
                              .norm(dim=-1))
        return torch.stack(errors)

    decisions = sim.config.episode_steps // repeat
    if args.chunks is not None:
        decisions = min(decisions, args.chunks * CHUNK)
    first = sim.state_dict()
    with torch.no_grad():
        base = rollout(start.expand(decisions, *shape).clone())
    sim.load_state_dict(first)
    print(f"base velocity error {float(base.mean()):.4f} m/s", flush=True)
    kept, t0 = [], time.time()
    for chunk in range(0, decisions, CHUNK):
        snapshot, n = sim.state_dict(), min(CHUNK, decisions - chunk)
        logits = start.expand(n, *shape).clone().requires_grad_(True)
        optimizer = torch.optim.Adam([logits], lr=0.3)
        best, bests = (float("inf"), logits.detach().clone()), []
        for _ in range(args.iters):
            sim.load_state_dict(snapshot)
            loss = rollout(logits).mean()
            if float(loss.detach()) < best[0]:
                best = (float(loss.detach()), logits.detach().clone())
            bests.append(best[0])  # bests[s]: the best loss after s Adam steps
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        sim.load_state_dict(snapshot)
        with torch.no_grad():
            kept.append(rollout(best[1]))
        marks = sorted({m for m in (0, *MILESTONES) if m < len(bests)} | {len(bests) - 1})
        trace = ", ".join(f"{m}: {bests[m]:.3f}" for m in marks)
        print(f"chunk {chunk // CHUNK}: {float(kept[-1].mean()):.3f} m/s "
              f"(best loss after Adam steps {trace}; {time.time() - t0:.0f} s)", flush=True)
    print(f"optimised velocity error {float(torch.cat(kept).mean()):.4f} m/s")


if __name__ == "__main__":
    main()
