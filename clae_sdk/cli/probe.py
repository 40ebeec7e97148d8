"""``clae probe``: select the latents that track a behavior's metrics."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from clae_sdk.dataset import ActivationDataset
from clae_sdk.probe import DEFAULT_K, DEFAULT_SPLITS, metric_values, probe_dataset
from clae_sdk.sae import load_sae

__all__ = ["metric_values", "probe"]


def probe(
    activations: Annotated[Path, typer.Option(help="Activation dataset (.safetensors).")],
    sae: Annotated[Path, typer.Option(help="SAE directory.")],
    metric: Annotated[list[str], typer.Option(help="Probe metric or column, repeatable.")],
    out: Annotated[Path, typer.Option(help="Where to write the probe result JSON.")],
    k: Annotated[int, typer.Option(min=1, help="Latents to keep.")] = DEFAULT_K,
    splits: Annotated[int, typer.Option(min=2, help="Trajectory splits.")] = DEFAULT_SPLITS,
) -> None:
    """Score every latent with the split-stable Pearson score and keep the top K."""
    result = probe_dataset(ActivationDataset.load(activations), load_sae(sae), metric, k, splits)
    result.save(out)
    top = ", ".join(f"{j} ({result.scores[j]:.3f})" for j in result.selected)
    Console().print(f"selected latents (score): {top}\nsaved {out}")
