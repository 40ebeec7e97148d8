"""PPO for the steering policy, in the style of CleanRL's ``ppo_continuous_action.py``.

One batched torch env (:class:`~clae_sdk.steering.env_protocol.BatchedEnv`) holds ``A``
agents that all act with one shared :class:`ActorCritic`. Each update collects
``num_steps`` steps of every agent, computes GAE advantages (never bootstrapping across a
``done``), and runs ``update_epochs`` epochs of ``num_minibatches`` clipped-surrogate
minibatch steps. ``global_step`` counts agent-steps (env steps x agents). With
``warm_start_episodes`` a fresh run first warm-starts the actor on the reward's gradient
through the env (:mod:`clae_sdk.steering.warm_start`), and before that, with
``distill_episodes``, fits it to edits that fly the behavior's teacher
(:mod:`clae_sdk.steering.distill`).

With a ``run_dir`` the trainer writes ``train_config.json``, ``scalars.csv`` (one row per
update), ``checkpoint.pt`` (every ``checkpoint_every`` updates and at the end),
``scalars.png`` and the final policy under ``actor/`` (see
:mod:`clae_sdk.steering.checkpoint`; a given ``model`` saves itself under its own
``artifact`` name, e.g. a trained navigation policy under ``policy/``). ``resume=True``
continues from ``checkpoint.pt``: model, optimizer, RNG states, scalar history, the last
observation and, for an env with ``state_dict`` / ``load_state_dict``, the env itself, so
the result on CPU is bit-identical to an uninterrupted run. An env without them is reset
with the seed ``seed + 1_000_003 * update`` on resume (the run then differs from an
uninterrupted one).
"""

from __future__ import annotations

import dataclasses
import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from clae_sdk.artifact_files import read_checkpoint
from clae_sdk.atomic import atomic_write, atomic_write_text
from clae_sdk.device import resolve_device
from clae_sdk.errors import ClaeError
from clae_sdk.progress import progress_bar
from clae_sdk.steering import ppo_loss
from clae_sdk.steering.actor_critic import ActorCritic, PPOModel
from clae_sdk.steering.distill import DistillLoss, distill
from clae_sdk.steering.env_protocol import BatchedEnv
from clae_sdk.steering.scalars import append_scalars, plot_scalars, write_scalars
from clae_sdk.steering.warm_start import warm_start

CHECKPOINT_FILE = "checkpoint.pt"
# Fields that may change between a run and its resumption (they do not alter the updates
# already made; a new ``total_steps`` does change the learning-rate schedule from then on).
RESUMABLE_CHANGES = ("total_steps", "device", "checkpoint_every")


@dataclass
class PPOConfig:
    """PPO settings; defaults follow CleanRL except the rollout shape (many agents)."""

    total_steps: int = 2_000_000
    """agent-steps to train for (env steps x agents); ``total_steps // batch`` updates"""
    num_steps: int = 64
    """rollout length per agent per update; batch = ``num_steps * num_agents``"""
    lr: float = 3e-4
    """Adam learning rate (``eps=1e-5``)"""
    anneal_lr: bool = True
    """decay the learning rate linearly to 0 over the updates"""
    gamma: float = 0.99
    """discount factor"""
    gae_lambda: float = 0.95
    """GAE lambda"""
    reward_scale: float = 1.0
    """rewards are multiplied by this before GAE (keeps values near unit scale; the logged
    ``episodic_return`` is unscaled)"""
    num_minibatches: int = 8
    """minibatches per epoch"""
    update_epochs: int = 10
    """epochs over each batch"""
    norm_adv: bool = True
    """normalise advantages per minibatch"""
    clip_coef: float = 0.2
    """surrogate clipping coefficient (also clips the value change with ``clip_vloss``)"""
    clip_vloss: bool = True
    """use the clipped value loss"""
    ent_coef: float = 0.0
    """entropy bonus coefficient"""
    vf_coef: float = 0.5
    """value loss coefficient"""
    max_grad_norm: float = 0.5
    """global gradient-norm clip"""
    target_kl: float | None = None
    """stop the epochs of an update once ``approx_kl`` exceeds this (None: never)"""
    norm_obs: bool = True
    """standardise observations with running statistics kept in the model (each rollout's
    observations are folded in after its optimisation; the next rollout uses them)"""
    head: str = "beta"
    """action head: ``beta``, ``gaussian`` or ``gaussian_tanh`` (see heads.py)"""
    hidden: int = 64
    """width of the two tanh hidden layers of the actor and of the critic"""
    start_concentration: float = 1.2
    """Beta head: the smaller Beta parameter of the start distribution around the env's
    ``action_start`` (> 1; larger explores less widely at first)"""
    thrust_std: float = 0.1
    """fine-tune / scratch: the starting standard deviation of the Gaussian on each thrust
    (in the thrusts' [-1, 1] units)"""
    distill_episodes: int = 0
    """episodes of distillation before the warm start: the deterministic action fitted to
    the edits that fly the behavior's teacher thrusts (``distill.py``; 0: none)"""
    distill_iters: int = 60
    """Adam steps of each decision's edit fitted to the teacher's thrusts"""
    distill_lr: float = 0.02
    """Adam learning rate of those edit fits"""
    distill_epochs: int = 4
    """passes over the distillation's data set after each of its episodes"""
    distill_loss: DistillLoss = "edits"
    """what the distillation fits: ``edits`` (the edits fitted to the teacher) or
    ``thrusts`` (the teacher's thrusts, through the frozen policy)"""
    distill_actor_lr: float = 1e-3
    """Adam learning rate of the actor's regression on the distillation's data set"""
    distill_actor_lr_end: float | None = None
    """the regression's learning rate in the distillation's last episode, reached in equal
    ratios per episode from ``distill_actor_lr`` (None: ``distill_actor_lr`` throughout)"""
    distill_hold: bool = False
    """``thrusts`` loss: fit the thrusts of every simulator step the edit is held for (one
    drawn per sample and pass), not only the decision's"""
    warm_start_episodes: int = 0
    """episodes of warm start before PPO: the deterministic action trained on the reward's
    gradient through the simulator (``warm_start.py``; 0: none)"""
    warm_start_window: int = 5
    """env steps per backpropagated window of the warm start"""
    warm_start_lr: float = 0.01
    """Adam learning rate of the warm start"""
    warm_start_clearance: float = 0.0
    """weight of the proximity penalty in the warm start's loss (0: none)"""
    warm_start_margin: float = 0.15
    """gap to a teammate or an obstacle (m) under which the proximity penalty starts"""
    warm_start_lookahead: float = 0.0
    """seconds ahead the proximity penalty reads the gaps (the drones moved on by their
    velocity; 0: the gaps as they are)"""
    seed: int = 0
    """seed of torch's RNG and of the first ``env.reset``"""
    device: str = "cpu"
    """``cpu``, ``cuda`` or ``auto``; the env must produce tensors on the same device"""
    checkpoint_every: int = 10
    """write ``checkpoint.pt`` every this many updates (and after the last one)"""


@dataclass
class PPOResult:
    """The trained model and one scalar row per update (the rows of ``scalars.csv``)."""

    model: PPOModel
    history: list[dict[str, float]]


Callback = Callable[[dict[str, float], PPOModel], None]


def _step(env: BatchedEnv, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor,
                                                            torch.Tensor, dict[str, Any]]:
    out = env.step(actions)
    info = out[3] if len(out) > 3 else {}
    return out[0], out[1], out[2], info or {}


def _rng_state(device: torch.device) -> dict[str, Any]:
    state: dict[str, Any] = {"torch": torch.get_rng_state()}
    if device.type == "cuda":
        state["cuda"] = torch.cuda.get_rng_state(device)
    return state


def _set_rng_state(state: dict[str, Any], device: torch.device) -> None:
    torch.set_rng_state(state["torch"].cpu())
    if device.type == "cuda" and "cuda" in state:
        torch.cuda.set_rng_state(state["cuda"].cpu(), device)


def _check_resumable(saved: dict[str, Any], cfg: PPOConfig, path: Path) -> None:
    now = dataclasses.asdict(cfg)
    saved = {**dataclasses.asdict(PPOConfig()), **saved}  # a newer field: its default
    changed = [k for k in now if k not in RESUMABLE_CHANGES and saved.get(k) != now[k]]
    if changed:
        diffs = ", ".join(f"{k}: {saved.get(k)!r} -> {now[k]!r}" for k in changed)
        raise ClaeError(f"{path}: cannot resume with a different config ({diffs})")


def _explained_variance(pred: torch.Tensor, target: torch.Tensor) -> float:
    var = target.var()
    return float("nan") if float(var) == 0.0 else float(1.0 - (target - pred).var() / var)


def check_batch(cfg: PPOConfig, num_agents: int) -> int:
    """The number of updates ``cfg`` makes with ``num_agents`` agents; raises unless it
    covers at least one batch split into minibatches of at least 2 samples."""
    batch_size = cfg.num_steps * num_agents
    num_updates = cfg.total_steps // batch_size
    if num_updates < 1 or batch_size // cfg.num_minibatches < 2:
        raise ClaeError(f"total_steps={cfg.total_steps} must cover at least one batch of "
                        f"num_steps x num_agents = {batch_size} agent-steps, split into "
                        f"{cfg.num_minibatches} minibatches of at least 2")
    return num_updates


def train_ppo(env: BatchedEnv, cfg: PPOConfig, run_dir: str | Path | None = None,
              resume: bool = False, progress: bool = True,
              callbacks: Sequence[Callback] = (), model: PPOModel | None = None) -> PPOResult:
    """Train a steering policy on ``env`` (or ``model``, for instance a
    :class:`~clae_sdk.steering.policy_actor_critic.PolicyActorCritic`); ``callbacks`` get
    each update's row and the model."""
    device = resolve_device(cfg.device)
    agents, batch_size = env.num_agents, cfg.num_steps * env.num_agents
    num_updates = check_batch(cfg, agents)
    run = Path(run_dir) if run_dir is not None else None
    ckpt_path = run / CHECKPOINT_FILE if run is not None else None

    torch.manual_seed(cfg.seed)
    if model is None:
        model = ActorCritic(env.obs_dim, env.action_low, env.action_high, cfg.head,
                            cfg.hidden, start=getattr(env, "action_start", None),
                            start_concentration=cfg.start_concentration)
    model = model.to(device)
    optimizer = torch.optim.Adam(model.parameters(), lr=cfg.lr, eps=1e-5)
    restorable = hasattr(env, "state_dict") and hasattr(env, "load_state_dict")
    history: list[dict[str, float]] = []
    start, global_step = 0, 0
    if resume and ckpt_path is not None and ckpt_path.is_file():
        state = read_checkpoint(ckpt_path)
        _check_resumable(state["config"], cfg, ckpt_path)
        model.load_state_dict(state["model"])
        optimizer.load_state_dict(state["optimizer"])
        history, start, global_step = state["history"], state["update"] + 1, state["global_step"]
        if restorable and state.get("env") is not None:
            env.load_state_dict(state["env"])
            next_obs, ep_return = state["next_obs"], state["ep_return"].to(device)
        else:  # the env cannot continue where it stopped: a fresh start, seeded by update
            next_obs = env.reset(seed=cfg.seed + 1_000_003 * start)
            ep_return = torch.zeros(agents, device=device)
        _set_rng_state(state["rng"], device)
    else:
        if cfg.distill_episodes > 0:
            distill(env, model, cfg.distill_episodes, cfg.distill_iters, cfg.distill_lr,
                    cfg.distill_epochs, cfg.distill_loss, cfg.seed, cfg.norm_obs, run,
                    progress, cfg.distill_hold, cfg.distill_actor_lr,
                    cfg.distill_actor_lr_end)
        if cfg.warm_start_episodes > 0:
            warm_start(env, model, cfg.warm_start_episodes, cfg.warm_start_window,
                       cfg.warm_start_lr, cfg.max_grad_norm, cfg.seed, cfg.norm_obs, run,
                       progress, cfg.warm_start_clearance, cfg.warm_start_margin,
                       cfg.warm_start_lookahead)
        next_obs = env.reset(seed=cfg.seed)
        ep_return = torch.zeros(agents, device=device)
    next_obs = next_obs.to(device, torch.float32)
    if run is not None:
        atomic_write_text(run / "train_config.json",
                          json.dumps(dataclasses.asdict(cfg), indent=2) + "\n")
        write_scalars(run / "scalars.csv", history)

    # rollout storage, [num_steps, agents, ...]
    obs_buf = torch.zeros(cfg.num_steps, agents, env.obs_dim, device=device)
    u_buf = torch.zeros(cfg.num_steps, agents, model.action_dim, device=device)
    logp_buf = torch.zeros(cfg.num_steps, agents, device=device)
    rew_buf = torch.zeros(cfg.num_steps, agents, device=device)
    done_buf = torch.zeros(cfg.num_steps, agents, dtype=torch.bool, device=device)
    val_buf = torch.zeros(cfg.num_steps, agents, device=device)

    t0, step0 = time.time(), global_step
    with progress_bar(progress) as bar:
        task = bar.add_task(f"train steering PPO ({cfg.head})", total=num_updates * batch_size,
                            completed=start * batch_size, info="")
        for update in range(start, num_updates):
            lr = cfg.lr * (1.0 - update / num_updates) if cfg.anneal_lr else cfg.lr
            for group in optimizer.param_groups:
                group["lr"] = lr

            # 1. rollout (no gradients); ``ended`` sums the returns of the episodes ended
            ended = torch.zeros(2, device=device)  # [sum of returns, number of episodes]
            reward_sum = torch.zeros((), device=device)  # unscaled, for ``step_reward``
            with torch.no_grad():
                for t in range(cfg.num_steps):
                    obs_buf[t] = next_obs
                    dist = model.distribution(next_obs)
                    u_buf[t] = u = dist.sample()
                    logp_buf[t], val_buf[t] = dist.log_prob(u), model.get_value(next_obs)
                    obs, reward, done, info = _step(env, dist.to_action(u))
                    reward = reward.to(device, torch.float32).reshape(agents)
                    done = done.to(device, torch.bool).reshape(agents)
                    ep_return += reward
                    reward_sum += reward.sum()
                    if "episodic_return" in info:
                        returned = info["episodic_return"].to(device, torch.float32).flatten()
                        ended[0] += returned.sum()
                        ended[1] += returned.numel()
                    else:
                        ended[0] += (ep_return * done).sum()
                        ended[1] += done.sum()
                    ep_return.masked_fill_(done, 0.0)
                    reward = reward * cfg.reward_scale  # values are in scaled units
                    if "truncated" in info:  # time limit: bootstrap with the value of s_final
                        cut = info["truncated"].to(device, torch.bool).reshape(agents) & done
                        final = info.get("final_obs")
                        boot = (model.get_value(final.to(device, torch.float32))
                                if final is not None else val_buf[t])
                        reward = ppo_loss.bootstrap_truncated(reward, boot, cut, cfg.gamma)
                    rew_buf[t], done_buf[t] = reward, done
                    next_obs = obs.to(device, torch.float32)
                    global_step += agents
                    bar.advance(task, agents)

            # 2. advantages
            with torch.no_grad():
                advantages = ppo_loss.gae(rew_buf, val_buf, done_buf, model.get_value(next_obs),
                                 cfg.gamma, cfg.gae_lambda)
                returns = advantages + val_buf
            b_obs = obs_buf.reshape(batch_size, env.obs_dim)
            b_u = u_buf.reshape(batch_size, model.action_dim)
            b_logp, b_adv = logp_buf.reshape(-1), advantages.reshape(-1)
            b_ret, b_val = returns.reshape(-1), val_buf.reshape(-1)

            # 3. optimisation
            clipfracs, approx_kl = [], torch.zeros((), device=device)
            pg_loss = v_loss = entropy_loss = torch.zeros((), device=device)
            for _epoch in range(cfg.update_epochs):
                order = torch.randperm(batch_size, device=device)
                for mb in torch.tensor_split(order, cfg.num_minibatches):
                    _, new_logp, entropy, new_value = model.get_action_and_value(
                        b_obs[mb], b_u[mb])
                    losses = ppo_loss.minibatch_losses(
                        new_logp, b_logp[mb], b_adv[mb], new_value, b_val[mb], b_ret[mb],
                        cfg.clip_coef, cfg.norm_adv, cfg.clip_vloss)
                    pg_loss, v_loss, approx_kl = losses.policy, losses.value, losses.approx_kl
                    clipfracs.append(losses.clipfrac)
                    entropy_loss = entropy.mean()
                    loss = pg_loss - cfg.ent_coef * entropy_loss + cfg.vf_coef * v_loss
                    optimizer.zero_grad(set_to_none=True)
                    loss.backward()
                    nn.utils.clip_grad_norm_(model.parameters(), cfg.max_grad_norm)
                    optimizer.step()
                if cfg.target_kl is not None and float(approx_kl) > cfg.target_kl:
                    break
            if cfg.norm_obs:  # the next rollout (and its optimisation) use the new statistics
                model.obs_norm.update(b_obs)

            # 4. logging and checkpoint
            row = {"update": update, "global_step": global_step,
                   "episodic_return": float(ended[0] / ended[1]),  # nan when none ended
                   "step_reward": float(reward_sum / batch_size),
                   "value_loss": float(v_loss.detach()), "policy_loss": float(pg_loss.detach()),
                   "entropy": float(entropy_loss.detach()), "approx_kl": float(approx_kl),
                   "clipfrac": float(torch.stack(clipfracs).mean()),
                   "explained_variance": _explained_variance(b_val, b_ret),
                   "sps": int((global_step - step0) / max(time.time() - t0, 1e-9)), "lr": lr}
            history.append(row)
            bar.update(task, info=f"ret {row['episodic_return']:.3g} "
                                  f"kl {row['approx_kl']:.2g} ev {row['explained_variance']:.2f}")
            if run is not None:
                append_scalars(run / "scalars.csv", row)
                if (update + 1) % cfg.checkpoint_every == 0 or update == num_updates - 1:
                    state = {"model": model.state_dict(), "optimizer": optimizer.state_dict(),
                             "update": update, "global_step": global_step,
                             "rng": _rng_state(device), "history": history,
                             "config": dataclasses.asdict(cfg), "next_obs": next_obs,
                             "ep_return": ep_return,
                             "env": env.state_dict() if restorable else None}
                    atomic_write(ckpt_path, lambda tmp, s=state: torch.save(s, tmp))
            for callback in callbacks:
                callback(row, model)

    if run is not None:
        model.save(run / model.artifact, extra={"recipe": "ppo",
                                                "train": dataclasses.asdict(cfg)})
        if history:
            plot_scalars(history, run / "scalars.png")
    return PPOResult(model, history)
