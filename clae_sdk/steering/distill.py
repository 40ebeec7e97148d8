"""Distillation of a behavior's teacher into the steering policy (DAgger on fitted edits).

A behavior may say which thrusts it would like each robot to fly
(``behavior.teacher_thrusts(state, obs, context) -> [E, N, 4]``; velocity: the expert
pilot's controller flying ``v* + K (v* - v)``). The steering policy cannot fly thrusts, only
edits of the frozen policy, so each decision's label is the edit that brings the edited
policy's thrusts closest to the teacher's at that step: :func:`fit_edit`, ``iters`` Adam
steps from the identity edit through the frozen policy and the SAE (no simulator), clamped
to the edit form's box. The steering policy's deterministic action (in the unit box) is then
regressed on those labels, DAgger-style: the first episode is flown by the fitted edits
themselves, every later one by the steering policy being trained, so it learns the edits
on the states its own flight reaches. Every episode's labels join the data set, and after
each episode the policy is fitted on all of it for ``epochs`` passes.

What the teacher cannot give (a collision penalty, the goal term) the gradient warm start
and PPO, which follow, still learn.
"""

from __future__ import annotations

from pathlib import Path

import torch

from clae_sdk.errors import ClaeError
from clae_sdk.progress import progress_bar
from clae_sdk.steering.actor_critic import PPOModel
from clae_sdk.steering.env import BehaviorEnv, Control
from clae_sdk.steering.scalars import write_scalars

DISTILL_FILE = "distill.csv"
COLUMNS = ("episode", "samples", "fit_error", "loss")
BATCH = 512


def fit_edit(control: Control, obs: torch.Tensor, thrusts: torch.Tensor, iters: int,
             lr: float) -> tuple[torch.Tensor, torch.Tensor]:
    """``(params [E, N, P], error [E, N])``: the edit (in the box of ``control``, a
    :class:`~clae_sdk.steering.env.SteeringObservation` or any
    :class:`~clae_sdk.steering.env.Control`) whose thrusts at ``obs`` come
    closest to ``thrusts``, after ``iters`` Adam steps from the identity edit, and the
    remaining squared distance of the thrusts."""
    low, high = control.low, control.high
    params = control.identity.expand(*obs.shape[:-1], -1).clone().requires_grad_(True)
    optimizer = torch.optim.Adam([params], lr=lr)
    with torch.enable_grad():
        for _ in range(iters):
            error = (control.thrusts(obs, params) - thrusts).square().sum(-1)
            optimizer.zero_grad(set_to_none=True)
            error.sum().backward()
            optimizer.step()
            with torch.no_grad():
                params.copy_(torch.maximum(torch.minimum(params, high), low))
    with torch.no_grad():
        error = (control.thrusts(obs, params) - thrusts).square().sum(-1)
    return params.detach(), error


def distill(env: BehaviorEnv, model: PPOModel, episodes: int, iters: int, lr: float,
            epochs: int, seed: int = 0, norm_obs: bool = True,
            run_dir: str | Path | None = None, progress: bool = True
            ) -> list[dict[str, float]]:
    """Fit ``model``'s deterministic action to the edits that fly ``env``'s behavior's
    teacher thrusts for ``episodes`` episodes (module doc); returns one row per episode,
    also written to ``run_dir/distill.csv``."""
    behavior = getattr(env, "behavior", None)
    if not hasattr(behavior, "teacher_thrusts"):
        named = (f"behavior {behavior.name!r}" if behavior is not None
                 else f"{type(env).__name__} (no behavior)")
        raise ClaeError(f"steer.distill_episodes needs a behavior with teacher_thrusts(); "
                        f"{named} has none (set distill_episodes = 0)")
    if iters < 1 or epochs < 1 or lr < 0:
        raise ClaeError(f"distill_iters and distill_epochs must be >= 1 and distill_lr >= 0, "
                        f"got {iters}, {epochs} and {lr}")
    control = env.observation
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-3)
    inputs: list[torch.Tensor] = []
    labels: list[torch.Tensor] = []
    rows: list[dict[str, float]] = []
    obs = env.reset(seed=seed)
    decisions = env.episode_steps // env.config.action_repeat
    generator = torch.Generator().manual_seed(seed)
    with progress_bar(progress) as bar:
        task = bar.add_task("distill (edits fitted to the teacher)", total=episodes, info="")
        for episode in range(episodes):
            fit_errors = []
            for _ in range(decisions):
                sim = env.sim
                thrusts = behavior.teacher_thrusts(sim.state, sim.obs, env.context)
                params, error = fit_edit(control, sim.obs, thrusts, iters, lr)
                fit_errors.append(float(error.mean()))
                label = params.reshape(env.num_agents, -1)
                inputs.append(obs)
                labels.append(control.unit(label))
                action = label if episode == 0 else model.act(obs, deterministic=True)
                obs = env.step(action)[0]
                bar.advance(task, 1 / decisions)
            if norm_obs:
                model.obs_norm.update(torch.cat(inputs[-decisions:]))
            loss = _regress(model, optimizer, torch.cat(inputs), torch.cat(labels), epochs,
                            generator)
            rows.append({"episode": episode, "samples": float(len(inputs) * env.num_agents),
                         "fit_error": sum(fit_errors) / len(fit_errors), "loss": loss})
            bar.update(task, info=f"loss {loss:.3g}")
    if run_dir is not None:
        write_scalars(Path(run_dir) / DISTILL_FILE, rows, COLUMNS)
    return rows


def _regress(model: PPOModel, optimizer: torch.optim.Optimizer, inputs: torch.Tensor,
             labels: torch.Tensor, epochs: int, generator: torch.Generator) -> float:
    """``epochs`` passes of minibatch MSE between the deterministic unit action and the
    unit labels; the last pass's mean loss."""
    total = 0.0
    for _ in range(epochs):
        order = torch.randperm(len(inputs), generator=generator).to(inputs.device)
        total, batches = 0.0, 0
        for start in range(0, len(inputs), BATCH):
            idx = order[start:start + BATCH]
            unit = model.distribution(inputs[idx]).deterministic()
            loss = (unit - labels[idx]).square().mean()
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            total, batches = total + float(loss.detach()), batches + 1
        total /= batches
    return total
