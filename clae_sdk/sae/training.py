"""Training an SAE basis on a tensor of activations with Adam."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from clae_sdk.progress import progress_bar
from clae_sdk.sae.base import SAEBasis


@dataclass
class SAETrainConfig:
    """Optimisation settings; ``l1_warm_up_steps`` ramps the sparsity penalty from 0."""

    steps: int = 5000
    batch_size: int = 1024
    lr: float = 1e-3
    l1_warm_up_steps: int = 500
    dead_feature_window: int = 1000
    seed: int = 0
    init_b_dec_to_mean: bool = True
    fold_decoder_norm: bool = True


def train_sae(
    sae: SAEBasis, activations: torch.Tensor, cfg: SAETrainConfig, progress: bool = True
) -> list[dict[str, float]]:
    """Train ``sae`` in place on ``activations`` (``N x d_in``); returns a per-step log."""
    data = activations.reshape(-1, activations.shape[-1]).to(sae.W_dec.device, sae.W_dec.dtype)
    gen = torch.Generator(device="cpu").manual_seed(cfg.seed)
    if cfg.init_b_dec_to_mean:
        with torch.no_grad():
            sae.b_dec.copy_(data.mean(0))
    opt = torch.optim.Adam(sae.parameters(), lr=cfg.lr)
    since_fired = torch.zeros(sae.d_sae, dtype=torch.long, device=data.device)
    history: list[dict[str, float]] = []
    with progress_bar(progress) as bar:
        task = bar.add_task("train SAE", total=cfg.steps, info="")
        for step in range(cfg.steps):
            idx = torch.randint(0, data.shape[0], (min(cfg.batch_size, data.shape[0]),),
                                generator=gen).to(data.device)
            l1_scale = min(1.0, (step + 1) / cfg.l1_warm_up_steps) if cfg.l1_warm_up_steps else 1.0
            out = sae.training_loss(data[idx], l1_scale=l1_scale)
            opt.zero_grad(set_to_none=True)
            out["loss"].backward()
            opt.step()
            with torch.no_grad():
                fired = (out["latents"] > 0).any(0)
                since_fired = torch.where(fired, torch.zeros_like(since_fired), since_fired + 1)
            if step % 100 == 0 or step == cfg.steps - 1:
                dead = int((since_fired > cfg.dead_feature_window).sum())
                row = {"step": step, "dead_latents": dead, "l1_scale": l1_scale}
                row.update({k: float(v.detach()) for k, v in out.items() if v.ndim == 0})
                history.append(row)
                bar.update(task, info=f"loss {row['loss']:.4g} dead {dead}")
            bar.advance(task)
    if cfg.fold_decoder_norm:
        sae.fold_W_dec_norm()
    return history
