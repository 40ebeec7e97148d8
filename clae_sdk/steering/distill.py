"""Distillation of a behavior's teacher into the steering policy (DAgger on fitted edits).

A behavior may say which thrusts it would like each robot to fly
(``behavior.teacher_thrusts(state, obs, context) -> [E, N, 4]``; velocity: the expert
pilot's controller flying ``v* + K (v* - v)``). The steering policy cannot fly thrusts, only
edits of the frozen policy. :func:`fit_edit` finds, at one decision, the edit whose thrusts
come closest to the teacher's: ``iters`` Adam steps from the identity edit through the
frozen policy and the SAE (no simulator), clamped to the edit form's box.

The policy is trained DAgger-style: the first episode is flown by the fitted edits, every
later one by the policy being trained, so it learns on the states its own flight reaches.
Every decision's samples join the data set, and after each episode the policy's
deterministic action is fitted on all of it for ``epochs`` passes of minibatch Adam, on one
of two losses (``loss``):

- ``"edits"``: the squared unit-box distance to the edit fitted at that decision (an edit
  fitted at every decision of every episode);
- ``"thrusts"``: the squared distance between the thrusts the policy's edit flies (through
  the frozen policy and the SAE) and the teacher's. An edit has more numbers than the four
  thrusts it sets, so this leaves the policy free to pick among the edits that fly the same
  thrusts, and only the first episode needs the fits. With ``hold`` the thrusts of every
  simulator step the edit is held for are kept (:class:`HeldSteps`), and each sample's
  loss is taken at one of them, drawn anew at every pass.

The episodes are flown through the env (with its edit's fade near cylinders, if any), but
the fits and losses leave the fade out: the policy is fitted to the teacher everywhere.
What the teacher cannot give (a collision penalty, the goal term) the gradient warm start
and PPO, which follow, still learn.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Literal, get_args

import torch

from clae_sdk.errors import ClaeError
from clae_sdk.progress import progress_bar
from clae_sdk.steering.actor_critic import PPOModel
from clae_sdk.steering.env import BehaviorEnv, Control
from clae_sdk.steering.heads import BoxDistribution
from clae_sdk.steering.scalars import write_scalars

DISTILL_FILE = "distill.csv"
COLUMNS = ("episode", "samples", "flown_error", "loss")
BATCH = 512
DistillLoss = Literal["edits", "thrusts"]
LOSSES: tuple[str, ...] = get_args(DistillLoss)
Objective = Callable[[torch.Tensor, BoxDistribution], torch.Tensor]
"""A minibatch loss: sample indices and the policy's distribution there -> scalar."""


def thrust_distance(control: Control, obs: torch.Tensor, params: torch.Tensor,
                    thrusts: torch.Tensor) -> torch.Tensor:
    """``[E, N]`` squared distance between the thrusts of the edit ``params [E, N, P]`` at
    ``obs [E, N, obs_dim]`` and ``thrusts [E, N, 4]``."""
    return (control.thrusts(obs, params) - thrusts).square().sum(-1)


class HeldSteps:
    """Called before each simulator step of ``env`` (``env.before_sim_step``), keeps the
    simulator's inputs and the teacher's thrusts of that step; :meth:`take` hands them over
    as ``([A, steps, 40], [A, steps, 4])``, the steps an edit was held for, and forgets them."""

    def __init__(self, env: BehaviorEnv):
        self.env, self.steps = env, []

    def __call__(self) -> None:
        sim = self.env.sim
        thrusts = self.env.behavior.teacher_thrusts(sim.state, sim.obs, self.env.context)
        self.steps.append((sim.obs, thrusts))

    def take(self) -> tuple[torch.Tensor, torch.Tensor]:
        agents = self.env.num_agents
        obs, thrusts = (torch.stack(list(k), 2).reshape(agents, len(self.steps), -1)
                        for k in zip(*self.steps, strict=True))
        self.steps = []
        return obs, thrusts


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
            error = thrust_distance(control, obs, params, thrusts)
            optimizer.zero_grad(set_to_none=True)
            error.sum().backward()
            optimizer.step()
            with torch.no_grad():
                params.copy_(torch.maximum(torch.minimum(params, high), low))
    with torch.no_grad():
        error = thrust_distance(control, obs, params, thrusts)
    return params.detach(), error


def distill(env: BehaviorEnv, model: PPOModel, episodes: int, iters: int, lr: float,
            epochs: int, loss: DistillLoss = "edits", seed: int = 0, norm_obs: bool = True,
            run_dir: str | Path | None = None, progress: bool = True, hold: bool = False,
            actor_lr: float = 1e-3, actor_lr_end: float | None = None
            ) -> list[dict[str, float]]:
    """Fit ``model``'s deterministic action for ``episodes`` episodes to the edits that fly
    ``env``'s behavior's teacher thrusts, by the ``loss`` ``"edits"`` or ``"thrusts"``
    (module doc; ``hold``: the thrusts over every step the edit is held for), by minibatch
    Adam at ``actor_lr`` (stepping down in equal ratios to ``actor_lr_end`` in the last
    episode, if given); returns one row per episode, also written to
    ``run_dir/distill.csv``."""
    behavior = getattr(env, "behavior", None)
    if not hasattr(behavior, "teacher_thrusts"):
        named = (f"behavior {behavior.name!r}" if behavior is not None
                 else f"{type(env).__name__} (no behavior)")
        raise ClaeError(f"steer.distill_episodes needs a behavior with teacher_thrusts(); "
                        f"{named} has none (set distill_episodes = 0)")
    if iters < 1 or epochs < 1 or lr < 0 or actor_lr <= 0:
        raise ClaeError(f"distill_iters and distill_epochs must be >= 1, distill_lr >= 0 and "
                        f"distill_actor_lr > 0, got {iters}, {epochs}, {lr} and {actor_lr}")
    if actor_lr_end is not None and actor_lr_end <= 0:
        raise ClaeError(f"steer.distill_actor_lr_end must be > 0 (or left out), "
                        f"got {actor_lr_end}")
    if loss not in LOSSES:
        raise ClaeError(f"steer.distill_loss must be one of {', '.join(LOSSES)}, got {loss!r}")
    if hold and loss != "thrusts":
        raise ClaeError(f"steer.distill_hold needs steer.distill_loss = \"thrusts\", "
                        f"got {loss!r}")
    # fitted without the edit's fade near cylinders (fade.py), if the env flies one: the
    # policy learns the teacher there too, for the steps where the fade lets it back in
    control = env.observation
    if getattr(control, "fade", None) is not None:
        control = dataclasses.replace(control, fade=None)
    optimizer = torch.optim.Adam(model.parameters(), lr=actor_lr)
    data: dict[str, list[torch.Tensor]] = {"inputs": [], "labels": [], "obs": [], "thrusts": []}
    rows: list[dict[str, float]] = []
    held = HeldSteps(env)
    obs = env.reset(seed=seed)
    decisions = env.episode_steps // env.config.action_repeat
    generator = torch.Generator().manual_seed(seed)
    env.before_sim_step = held if hold else None
    try:
        with progress_bar(progress) as bar:
            task = bar.add_task(f"distill (the teacher's {loss})", total=episodes, info="")
            for episode in range(episodes):
                optimizer.param_groups[0]["lr"] = _actor_lr(actor_lr, actor_lr_end, episode,
                                                            episodes)
                flown = []
                for _ in range(decisions):
                    sim = env.sim
                    thrusts = behavior.teacher_thrusts(sim.state, sim.obs, env.context)
                    if episode == 0 or loss == "edits":
                        label = fit_edit(control, sim.obs, thrusts, iters, lr)[0]
                        label = label.reshape(env.num_agents, -1)
                    action = label if episode == 0 else model.act(obs, deterministic=True)
                    with torch.no_grad():
                        error = thrust_distance(control, sim.obs,
                                                action.reshape(*sim.obs.shape[:-1], -1), thrusts)
                    flown.append(float(error.mean()))
                    data["inputs"].append(obs)
                    if loss == "edits":
                        data["labels"].append(control.unit(label))
                    elif not hold:
                        data["obs"].append(sim.obs.reshape(env.num_agents, 1, -1))
                        data["thrusts"].append(thrusts.reshape(env.num_agents, 1, -1))
                    obs = env.step(action)[0]
                    if hold:
                        for k, steps in zip(("obs", "thrusts"), held.take(), strict=True):
                            data[k].append(steps)
                    bar.advance(task, 1 / decisions)
                if norm_obs:
                    model.obs_norm.update(torch.cat(data["inputs"][-decisions:]))
                inputs, labels, seen, wanted = (torch.cat(data[k]) if data[k] else None
                                                for k in ("inputs", "labels", "obs", "thrusts"))
                objective = _objective(loss, control, labels, seen, wanted, generator)
                value = _regress(model, optimizer, inputs, objective, epochs, generator)
                rows.append({"episode": episode, "samples": float(len(inputs)),
                             "flown_error": sum(flown) / len(flown), "loss": value})
                bar.update(task, info=f"loss {value:.3g}")
    finally:
        env.before_sim_step = None
    if run_dir is not None:
        write_scalars(Path(run_dir) / DISTILL_FILE, rows, COLUMNS)
    return rows


def _actor_lr(start: float, end: float | None, episode: int, episodes: int) -> float:
    """The regression's learning rate in ``episode`` of ``episodes``: ``start`` times equal
    ratios per episode that reach ``end`` in the last one (``start`` if ``end`` is None)."""
    if end is None or episodes == 1:
        return start
    return start * (end / start) ** (episode / (episodes - 1))


def _objective(loss: DistillLoss, control: Control, labels: torch.Tensor | None,
               obs: torch.Tensor | None, thrusts: torch.Tensor | None,
               generator: torch.Generator) -> Objective:
    """The minibatch loss of ``loss`` at the sample indices ``idx``, given the policy's
    distribution there: the squared unit-box distance to the fitted edits ``labels``
    (``"edits"``), or the squared distance of the thrusts its edits fly at ``obs
    [samples, steps, 40]`` to the teacher's ``thrusts [samples, steps, 4]`` (``"thrusts"``)
    at one of the ``steps`` drawn per sample."""

    def edits(idx: torch.Tensor, dist: BoxDistribution) -> torch.Tensor:
        return (dist.deterministic() - labels[idx]).square().mean()

    def thrust(idx: torch.Tensor, dist: BoxDistribution) -> torch.Tensor:
        params = dist.to_action(dist.deterministic()).unsqueeze(1)
        step = (torch.randint(obs.shape[1], (len(idx),), generator=generator).to(idx.device)
                if obs.shape[1] > 1 else 0)
        return thrust_distance(control, obs[idx, step].unsqueeze(1), params,
                               thrusts[idx, step].unsqueeze(1)).mean()

    return edits if loss == "edits" else thrust


def _regress(model: PPOModel, optimizer: torch.optim.Optimizer, inputs: torch.Tensor,
             loss_of: Objective, epochs: int, generator: torch.Generator) -> float:
    """``epochs`` passes of minibatch Adam on ``loss_of(indices, the policy's distribution
    at inputs[indices])``; the last pass's mean loss."""
    total = 0.0
    for _ in range(epochs):
        order = torch.randperm(len(inputs), generator=generator).to(inputs.device)
        total, batches = 0.0, 0
        for start in range(0, len(inputs), BATCH):
            idx = order[start:start + BATCH]
            loss = loss_of(idx, model.distribution(inputs[idx]))
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            total, batches = total + float(loss.detach()), batches + 1
        total /= batches
    return total
