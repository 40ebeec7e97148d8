"""The base-policy training recipe: DAgger imitation of the reactive expert pilot.

Iteration ``i`` flies ``envs`` noisy episodes in which each robot, at each step, executes
the expert's action with probability ``beta_i = beta_decay ** i`` and the student's
otherwise; every ``keep_every``-th step is labelled with the expert's action and appended
to the dataset (one shard per iteration, on disk), for the robots that have not crashed
(a robot after a collision or floor contact flies states the policy should never reach).
The student (the attention network) is then fitted to the whole dataset by mean squared
error, evaluated deterministically, and checkpointed. ``resume`` continues from the last
finished iteration to the same result as an uninterrupted run (every iteration reseeds
from ``seed`` and ``i``).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

from clae_sdk.artifact_files import read_checkpoint
from clae_sdk.atomic import atomic_write, atomic_write_text
from clae_sdk.eval import evaluate_policy
from clae_sdk.policies.attention import AttentionNavPolicy, AttentionPolicyConfig
from clae_sdk.policies.checkpoint import save_policy
from clae_sdk.policies.expert import ExpertPilot
from clae_sdk.progress import progress_bar
from clae_sdk.sim.core import Simulator
from clae_sdk.sim.observations import SDF_CENTER
from clae_sdk.sim.params import SimConfig

NEIGHBOR = slice(19, 22)  # observation indices of the nearest neighbor's relative position


@dataclass
class BaseTrainConfig:
    """Settings of ``clae base train`` (defaults reproduce the shipped checkpoint)."""

    seed: int = 0
    iterations: int = 30
    envs: int = 128
    episode_seconds: float = 15.0
    keep_every: int = 4
    beta_decay: float = 0.5
    epochs: int = 4
    batch_size: int = 4096
    lr: float = 3e-3
    lr_final: float = 3e-4
    near_obstacle: float = 0.35  # m of SDF clearance under which samples weigh more
    near_neighbor: float = 0.5  # m to the nearest neighbor under which samples weigh more
    near_weight: float = 10.0
    hidden: int = 10
    feed_forward: int = 128
    scenarios: tuple[str, ...] = ("o_random", "square_to_square")
    eval_episodes: int = 64
    eval_seconds: float = 15.0
    device: str = "cpu"
    extra: dict = field(default_factory=dict)


def _seed(cfg: BaseTrainConfig, iteration: int, salt: int) -> int:
    return cfg.seed * 1_000_003 + iteration * 101 + salt


@torch.no_grad()
def collect(student: AttentionNavPolicy, expert: ExpertPilot, cfg: BaseTrainConfig,
            iteration: int, bar=None, task=None) -> dict[str, torch.Tensor]:
    """One DAgger rollout: observations and expert labels of the mixed policy's states."""
    scenario = cfg.scenarios[iteration % len(cfg.scenarios)]
    sim = Simulator(cfg.envs, 8, scenario, noise=True, seed=_seed(cfg, iteration, 1),
                    device=cfg.device, episode_seconds=cfg.episode_seconds)
    gen = torch.Generator(device=sim.device).manual_seed(_seed(cfg, iteration, 2))
    beta = cfg.beta_decay ** iteration
    obs, kept_obs, kept_act = sim.obs, [], []
    for step in range(sim.config.episode_steps):
        label = expert(obs)
        if beta < 1.0:
            use_expert = torch.rand(obs.shape[:2], generator=gen, device=sim.device) < beta
            action = torch.where(use_expert.unsqueeze(-1), label, student(obs))
        else:
            action = label
        if step % cfg.keep_every == 0:  # robots that crashed leave the data set
            intact = ~sim.state.collided & (sim.state.ep_floor_contacts == 0)
            kept_obs.append(obs[intact].cpu())
            kept_act.append(label[intact].cpu())
        obs, _ = sim.step(action)
        if bar is not None:
            bar.advance(task)
    return {"obs": torch.cat(kept_obs), "action": torch.cat(kept_act)}


def fit(student: AttentionNavPolicy, opt: torch.optim.Optimizer, data: dict[str, torch.Tensor],
        cfg: BaseTrainConfig, iteration: int, lr: float) -> float:
    """Epochs of minibatch MSE on the aggregated dataset; returns the last epoch's loss."""
    gen = torch.Generator().manual_seed(_seed(cfg, iteration, 3))
    for group in opt.param_groups:
        group["lr"] = lr
    obs, act = data["obs"].to(cfg.device), data["action"].to(cfg.device)
    loss_sum = torch.zeros(())
    for _ in range(cfg.epochs):
        order = torch.randperm(len(obs), generator=gen).to(cfg.device)
        loss_sum, batches = torch.zeros((), device=cfg.device), 0
        for start in range(0, len(obs), cfg.batch_size):
            idx = order[start:start + cfg.batch_size]
            near = ((obs[idx, SDF_CENTER] < cfg.near_obstacle)
                    | (obs[idx, NEIGHBOR].norm(dim=-1) < cfg.near_neighbor))
            weight = 1.0 + (cfg.near_weight - 1.0) * near.float()
            loss = ((student(obs[idx]) - act[idx]).pow(2).mean(-1) * weight).mean()
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            loss_sum, batches = loss_sum + loss.detach(), batches + 1
    return float(loss_sum / max(batches, 1))


def _shard_path(run: Path, iteration: int) -> Path:
    return run / "data" / f"iter_{iteration:03d}.safetensors"


def _lr(cfg: BaseTrainConfig, iteration: int) -> float:
    frac = iteration / max(cfg.iterations - 1, 1)
    return cfg.lr * (cfg.lr_final / cfg.lr) ** frac


def train_base_policy(run_dir: str | Path, cfg: BaseTrainConfig, resume: bool = False,
                      progress: bool = True) -> list[dict[str, float]]:
    """Run the recipe into ``run_dir`` (shards, checkpoint, final policy, history)."""
    run = Path(run_dir)
    state_path = run / "checkpoint" / "train_state.pt"
    torch.manual_seed(cfg.seed)
    student = AttentionNavPolicy(AttentionPolicyConfig(hidden=cfg.hidden,
                                                       feed_forward=cfg.feed_forward))
    student = student.to(cfg.device)
    opt = torch.optim.Adam(student.parameters(), lr=cfg.lr)
    history: list[dict[str, float]] = []
    start = 0
    if resume and state_path.is_file():
        state = read_checkpoint(state_path, cfg.device)
        student.load_state_dict(state["model"])
        opt.load_state_dict(state["optimizer"])
        history, start = state["history"], state["iteration"] + 1
    atomic_write_text(run / "train_config.json",
                      json.dumps(dataclasses.asdict(cfg), indent=2) + "\n")
    expert = ExpertPilot().to(cfg.device)
    steps = SimConfig(episode_seconds=cfg.episode_seconds).episode_steps
    # the dataset so far: earlier iterations' shards from disk, then each new one in memory
    shards = [load_file(str(_shard_path(run, i)))
              for i in range(start if start < cfg.iterations else 0)]
    with progress_bar(progress) as bar:
        task = bar.add_task("train base policy", total=cfg.iterations * steps,
                            completed=start * steps, info="")
        for it in range(start, cfg.iterations):
            student.eval()
            shard = collect(student, expert, cfg, it, bar, task)
            atomic_write(_shard_path(run, it), lambda tmp, s=shard: save_file(s, str(tmp)))
            shards.append(shard)
            data = {k: torch.cat([s[k] for s in shards]) for k in ("obs", "action")}
            if it == 0:
                student.set_normalization(data["obs"])
            student.train()
            torch.manual_seed(_seed(cfg, it, 4))
            loss = fit(student, opt, data, cfg, it, _lr(cfg, it))
            student.eval()
            metrics = evaluate_policy(student, "o_random", cfg.eval_episodes,
                                      seed=_seed(cfg, it, 5), batch=cfg.eval_episodes,
                                      episode_seconds=cfg.eval_seconds,
                                      device=cfg.device, progress=False)
            row = {"iteration": it, "samples": len(data["obs"]), "loss": loss,
                   "beta": cfg.beta_decay ** it, **metrics.as_dict()}
            history.append(row)
            bar.update(task, info=f"it {it} loss {loss:.4f} CF {metrics.collision_free_rate:.2f}"
                                  f" SR {metrics.success_rate:.2f}")
            state = {"model": student.state_dict(), "optimizer": opt.state_dict(),
                     "iteration": it, "history": history, "config": dataclasses.asdict(cfg)}
            atomic_write(state_path, lambda tmp, s=state: torch.save(s, tmp))
            atomic_write_text(run / "history.json", json.dumps(history, indent=2) + "\n")
    save_policy(student.cpu(), run / "policy",
                extra={"recipe": "dagger", "train": dataclasses.asdict(cfg)})
    return history
