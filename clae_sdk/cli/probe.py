"""``clae probe``: select the latents that track a behavior's metrics."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import torch
import typer
from rich.console import Console

from clae_sdk.dataset import ActivationDataset
from clae_sdk.errors import ClaeError
from clae_sdk.probe import probe as run_probe
from clae_sdk.sae import load_sae


def metric_values(data: ActivationDataset, name: str) -> torch.Tensor:
    """A registered probe metric computed on the dataset's columns, or a column itself.

    A registered metric is used when the dataset has every column it reads; otherwise a
    dataset column of that name is used as it is."""
    from clae_sdk.plugins import get_registry

    registry = get_registry()
    metric = registry.get("probe_metrics", name) if name in registry.names("probe_metrics") \
        else None
    missing = [c for c in getattr(metric, "columns", ()) if c not in data.columns]
    if metric is not None and not missing:
        return metric.compute(data.columns).float()
    if name in data.columns:
        return data.columns[name].float().reshape(-1)
    if metric is not None:
        raise ClaeError(f"--metric {name!r} reads columns {', '.join(missing)}, which the "
                        f"dataset lacks; it has: {', '.join(sorted(data.columns))}")
    accepted = sorted(set(registry.names("probe_metrics")) | set(data.columns))
    raise ClaeError(f"--metric {name!r}: not a probe metric or dataset column; "
                    f"accepted: {', '.join(accepted)}")


def probe(
    activations: Annotated[Path, typer.Option(help="Activation dataset (.safetensors).")],
    sae: Annotated[Path, typer.Option(help="SAE directory.")],
    metric: Annotated[list[str], typer.Option(help="Probe metric or column, repeatable.")],
    out: Annotated[Path, typer.Option(help="Where to write the probe result JSON.")],
    k: Annotated[int, typer.Option(min=1, help="Latents to keep.")] = 8,
    splits: Annotated[int, typer.Option(min=2, help="Trajectory splits.")] = 5,
) -> None:
    """Score every latent with the split-stable Pearson score and keep the top K."""
    data = ActivationDataset.load(activations)
    basis = load_sae(sae)
    with torch.no_grad():
        latents = basis.encode(data.activations)
    metrics = {name: metric_values(data, name) for name in metric}
    result = run_probe(latents, metrics, data.traj_id, k=k, n_splits=splits)
    result.save(out)
    top = ", ".join(f"{j} ({result.scores[j]:.3f})" for j in result.selected)
    Console().print(f"selected latents (score): {top}\nsaved {out}")
