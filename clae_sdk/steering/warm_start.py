"""Warm start of the steering policy by backpropagation through the simulator.

The simulator, the frozen policy, the SAE edit and a behavior's task reward are all
differentiable torch code, so before PPO the actor's deterministic action (the Beta mean)
can be trained on the reward's gradient directly: run the env for a window of
``warm_start_window`` steps with the deterministic action, sum the rewards, backpropagate
through every simulator step of the window to the actor's weights, take an Adam step,
cut the graph (:meth:`~clae_sdk.steering.env.BehaviorEnv.detach`) and go on, for
``warm_start_episodes`` episodes. The collision terms of the reward are counts and carry
no gradient, so the loss can add one the gradient does see before a crash:
``warm_start_clearance`` times the env's proximity penalty (every gap to a teammate or an
obstacle under ``warm_start_margin`` metres, ``warm_start_lookahead`` seconds ahead,
:mod:`clae_sdk.sim.clearance`) after each step. The warm start learns the task term (and
keeps its distances), and PPO, which follows from the warm-started actor, learns the rest
(and the spread of the action distribution). The observations are inputs, as in PPO, and
are not differentiated.
"""

from __future__ import annotations

import math
from pathlib import Path

import torch
from torch import nn

from clae_sdk.errors import ClaeError
from clae_sdk.progress import progress_bar
from clae_sdk.steering.actor_critic import PPOModel
from clae_sdk.steering.env_protocol import DifferentiableEnv
from clae_sdk.steering.scalars import write_scalars

WARM_START_FILE = "warm_start.csv"
COLUMNS = ("window", "episodes", "reward", "proximity", "grad_norm")


def warm_start(env: DifferentiableEnv, model: PPOModel, episodes: int, window: int,
               lr: float, max_grad_norm: float, seed: int = 0, norm_obs: bool = True,
               run_dir: str | Path | None = None, progress: bool = True,
               clearance: float = 0.0, margin: float = 0.15, lookahead: float = 0.0
               ) -> list[dict[str, float]]:
    """Train ``model``'s deterministic action on the summed rewards of ``window``-step
    windows for ``episodes`` episodes, less ``clearance`` times the env's proximity
    penalty under ``margin`` metres, ``lookahead`` seconds ahead, after each step (module
    doc); returns one row per window, also written to ``run_dir/warm_start.csv`` (with the
    penalty per step, also where it is not trained on, if the env has one)."""
    needs = ["advance", "detach"] + (["proximity_penalty"] if clearance else [])
    missing = [f"{name}()" for name in needs if not hasattr(env, name)]
    if missing:
        named = [f"{name}()" for name in needs]
        raise ClaeError(f"warm start needs an env with {', '.join(named[:-1])} and "
                        f"{named[-1]} (gradients through the simulator); "
                        f"{type(env).__name__} has no {', '.join(missing)}")
    if window < 1:
        raise ClaeError(f"warm_start_window must be >= 1, got {window}")
    if clearance < 0 or (clearance and margin <= 0) or lookahead < 0:
        raise ClaeError(f"warm_start_clearance must be >= 0, warm_start_margin > 0 m and "
                        f"warm_start_lookahead >= 0 s, got {clearance}, {margin} and "
                        f"{lookahead}")
    watch = hasattr(env, "proximity_penalty") and margin > 0
    optimizer = torch.optim.Adam(model.parameters(), lr=lr)
    rows: list[dict[str, float]] = []
    obs, done_episodes = env.reset(seed=seed), 0.0
    with progress_bar(progress) as bar:
        task = bar.add_task("warm start (gradients through the simulator)", total=episodes,
                            info="")
        while done_episodes < episodes:
            env.detach()
            seen, total, near = [], torch.zeros(()), torch.zeros(())
            for _ in range(window):
                seen.append(obs)
                dist = model.distribution(obs)
                obs, reward, done = env.advance(dist.to_action(dist.deterministic()))[:3]
                total = total + reward.mean()
                if clearance:
                    near = near + _proximity(env, margin, lookahead)
                elif watch:  # recorded, not trained on
                    with torch.no_grad():
                        near = near + _proximity(env, margin, lookahead)
                finished = float(done.float().mean())
                done_episodes += finished
                bar.advance(task, finished)
            loss = (clearance * near - total) / window
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            grad_norm = float(nn.utils.clip_grad_norm_(model.parameters(), max_grad_norm))
            if math.isfinite(grad_norm):  # a non-finite gradient leaves the weights alone
                optimizer.step()
            if norm_obs:
                model.obs_norm.update(torch.cat(seen))
            rows.append({"window": len(rows), "episodes": done_episodes,
                         "reward": float(total.detach()) / window,
                         "proximity": float(near.detach()) / window,
                         "grad_norm": grad_norm})
            bar.update(task, info=f"reward {rows[-1]['reward']:.3g}")
    env.detach()
    if run_dir is not None:
        write_scalars(Path(run_dir) / WARM_START_FILE, rows, COLUMNS)
    return rows


def _proximity(env: DifferentiableEnv, margin: float, lookahead: float) -> torch.Tensor:
    """The env's mean proximity penalty (an env without a lookahead is asked without one)."""
    if lookahead:
        return env.proximity_penalty(margin, lookahead).mean()
    return env.proximity_penalty(margin).mean()
