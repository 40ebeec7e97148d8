"""Steering-policy training throughput: agent-steps per second of PPO in the steering env.

One agent-step is one robot advanced by one 100 Hz simulator step *with* the frozen base
policy's forward pass split at its intervention point, the SAE encode / edit / decode and
the behavior's reward and observation (velocity: the min-snap reference and the CBF
filter); a steering decision additionally runs the steering policy (and, in training, PPO's
sampling, GAE and updates). With ``action_repeat = K`` one decision is K agent-steps.

Two measurements per setting, in one process so their ratio is meaningful:

* ``env``: ``SteeringEnv.step`` alone, with random edits (no steering policy);
* ``ppo``: ``train_ppo`` for a few updates (everything a training run does).

The SAE and latents are the shipped velocity ``clae`` run's (``--run`` takes another run
directory). Writes the "Steering throughput" section of docs/benchmarks.md (``--no-write``
to only print).

    python benchmarks/steering_throughput.py --threads 2
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import torch
from doc_section import DOC, publish

from clae_sdk.steering import PPOConfig, train_ppo
from clae_sdk.steering.build import build_steering_env
from clae_sdk.steering.env import SteeringEnvConfig

SECTION = "## Steering throughput"


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--run", type=Path, default=None,
                   help="run directory with sae/ and steer/steer_config.json "
                        "(default: the shipped velocity clae run)")
    p.add_argument("--envs", type=int, default=64)
    p.add_argument("--repeats", type=int, nargs="+", default=None,
                   help="action_repeat values to measure (default: 1, 10 and the run's)")
    p.add_argument("--updates", type=int, default=6, help="PPO updates per measurement")
    p.add_argument("--threads", type=int, default=None, help="torch intra-op threads")
    p.add_argument("--no-write", action="store_true")
    return p.parse_args()


def steering_run(run: Path | None) -> tuple[Path, list[int], str, int, int]:
    """SAE dir, latents, splice, action_repeat and actor width of ``run`` (default: the
    shipped velocity clae run)."""
    from clae_sdk.shipping import with_shipped
    from clae_sdk.steering.checkpoint import load_actor
    from clae_sdk.steering.method_specs import MethodSpec, spec_from_run

    spec = (with_shipped(MethodSpec("clae"), "velocity") if run is None
            else spec_from_run(MethodSpec("clae"), run / "steer", "velocity"))
    return (spec.sae, list(spec.latents), spec.splice, spec.action_repeat,
            load_actor(spec.actor).hidden)


def measure(sae: Path, latents: list[int], splice: str, envs: int, repeat: int,
            updates: int, hidden: int) -> dict[str, float]:
    """Agent-steps/s of the env alone and of PPO training, for one ``action_repeat``."""
    cfg = SteeringEnvConfig(num_envs=envs, splice=splice, action_repeat=repeat)
    env = build_steering_env(sae, latents, config=cfg)
    env.reset(seed=0)
    low, high = env.action_low, env.action_high
    steps = 16
    start = time.perf_counter()
    for _ in range(steps):
        env.step(low + torch.rand(env.num_agents, env.num_params) * (high - low))
    env_rate = steps * env.num_agents * repeat / (time.perf_counter() - start)
    ppo = PPOConfig(total_steps=updates * 16 * env.num_agents, num_steps=16, hidden=hidden,
                    checkpoint_every=10**9)
    start = time.perf_counter()
    train_ppo(env, ppo, progress=False)
    seconds = time.perf_counter() - start
    return {"repeat": repeat, "agents": env.num_agents, "env": env_rate,
            "ppo": ppo.total_steps * repeat / seconds,
            "decisions": ppo.total_steps / seconds}


def main() -> None:
    args = parse()
    if args.threads:
        torch.set_num_threads(args.threads)
    sae, latents, splice, repeat, hidden = steering_run(args.run)
    shown = sae.resolve()
    root = Path(__file__).resolve().parents[1]
    shown = shown.relative_to(root) if shown.is_relative_to(root) else shown
    repeats = args.repeats or sorted({1, 10, repeat})
    rows = [measure(sae, latents, splice, args.envs, k, args.updates, hidden) for k in repeats]
    lines = [SECTION, "",
             f"Velocity behavior, {args.envs} envs x 8 robots, SAE `{shown}` ({len(latents)} "
             f"latents, {splice} splice; the run acts every {repeat} steps), a steering "
             f"actor {hidden} units wide, torch {torch.__version__}, "
             f"{torch.get_num_threads()} thread(s), CPU. Agent-steps/s count simulator steps "
             "of one robot including the base policy, SAE and behavior; `ppo` adds the "
             "steering policy's forward passes, sampling and the PPO updates.", "",
             "| action_repeat | env agent-steps/s | PPO agent-steps/s | PPO decisions/s |",
             "| ---: | ---: | ---: | ---: |"]
    lines += [f"| {r['repeat']} | {r['env']:,.0f} | {r['ppo']:,.0f} | {r['decisions']:,.0f} |"
              for r in rows]
    command = "python benchmarks/steering_throughput.py" + (
        f" --threads {args.threads}" if args.threads else "")
    lines += ["", f"Command: `{command}`", ""]
    publish("\n".join(lines), SECTION, None if args.no_write else DOC)


if __name__ == "__main__":
    main()
