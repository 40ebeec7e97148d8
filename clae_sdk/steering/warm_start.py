"""Warm start of the steering policy by backpropagation through the simulator.

The simulator, the frozen policy, the SAE edit and a behavior's task reward are all
differentiable torch code, so before PPO the actor's deterministic action (the Beta mean)
can be trained on the reward's gradient directly: run the env for a window of
``warm_start_window`` steps with the deterministic action, sum the rewards, backpropagate
through every simulator step of the window to the actor's weights, take an Adam step,
cut the graph (:meth:`~clae_sdk.steering.env.BehaviorEnv.detach`) and go on, for
``warm_start_episodes`` episodes. The collision terms of the reward are counts and carry
no gradient: the warm start learns the task term, and PPO, which follows from the
warm-started actor, learns the rest (and the spread of the action distribution). The
observations are inputs, as in PPO, and are not differentiated.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Protocol

import torch
from torch import nn

from clae_sdk.atomic import atomic_write
from clae_sdk.errors import ClaeError
from clae_sdk.progress import progress_bar
from clae_sdk.steering.actor_critic import PPOModel

WARM_START_FILE = "warm_start.csv"
COLUMNS = ("window", "episodes", "reward", "grad_norm")


class DifferentiableEnv(Protocol):
    """A batched env whose :meth:`advance` is :meth:`step` with gradients (the reward's
    graph reaches back to the actions since the last :meth:`detach`)."""

    num_agents: int

    def reset(self, seed: int | None = None) -> torch.Tensor: ...

    def advance(self, actions: torch.Tensor) -> tuple[Any, ...]:
        """``(obs, reward, done[, info])`` as ``step`` returns them."""

    def detach(self) -> None: ...


def warm_start(env: DifferentiableEnv, model: PPOModel, episodes: int, window: int,
               lr: float, max_grad_norm: float, seed: int = 0, norm_obs: bool = True,
               run_dir: str | Path | None = None, progress: bool = True
               ) -> list[dict[str, float]]:
    """Train ``model``'s deterministic action on the summed rewards of ``window``-step
    windows for ``episodes`` episodes (module doc); returns one row per window, also
    written to ``run_dir/warm_start.csv``."""
    if not (hasattr(env, "advance") and hasattr(env, "detach")):
        raise ClaeError(f"warm start needs an env with advance() and detach() (gradients "
                        f"through the simulator); {type(env).__name__} has none")
    if window < 1:
        raise ClaeError(f"warm_start_window must be >= 1, got {window}")
    optimizer = torch.optim.Adam(model.parameters(), lr=lr)
    rows: list[dict[str, float]] = []
    obs, done_episodes = env.reset(seed=seed), 0.0
    with progress_bar(progress) as bar:
        task = bar.add_task("warm start (gradients through the simulator)", total=episodes,
                            info="")
        while done_episodes < episodes:
            env.detach()
            seen, total = [], 0.0
            for _ in range(window):
                seen.append(obs)
                dist = model.distribution(obs)
                obs, reward, done = env.advance(dist.to_action(dist.deterministic()))[:3]
                total = total + reward.mean()
                finished = float(done.float().mean())
                done_episodes += finished
                bar.advance(task, finished)
            loss = -total / window
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            grad_norm = float(nn.utils.clip_grad_norm_(model.parameters(), max_grad_norm))
            if math.isfinite(grad_norm):  # a non-finite gradient leaves the weights alone
                optimizer.step()
            if norm_obs:
                model.obs_norm.update(torch.cat(seen))
            rows.append({"window": len(rows), "episodes": done_episodes,
                         "reward": float(-loss.detach()), "grad_norm": grad_norm})
            bar.update(task, info=f"reward {rows[-1]['reward']:.3g}")
    env.detach()
    if run_dir is not None:
        write_rows(Path(run_dir) / WARM_START_FILE, rows)
    return rows


def write_rows(path: Path, rows: list[dict[str, float]]) -> Path:
    """The warm start's rows as CSV (atomically)."""
    def write(tmp: Path) -> None:
        with tmp.open("w", newline="") as fh:
            out = csv.DictWriter(fh, COLUMNS)
            out.writeheader()
            out.writerows(rows)

    return atomic_write(path, write)
