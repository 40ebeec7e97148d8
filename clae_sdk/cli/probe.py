"""``clae probe``: select the latents that track a behavior's metrics."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from clae_sdk.dataset import ActivationDataset
from clae_sdk.probe import DEFAULT_K, DEFAULT_SPLITS, metric_values, probe_dataset
from clae_sdk.sae import load_sae

__all__ = ["metric_values", "probe"]


def probe(
    activations: Annotated[Path, typer.Option(help="Activation dataset (.safetensors).")],
    sae: Annotated[Path, typer.Option(help="SAE directory.")],
    out: Annotated[Path, typer.Option(
        metavar="FILE", help="Where to write the probe result JSON.")],
    metric: Annotated[list[str] | None, typer.Option(
        help="Probe metric or column, repeatable (default: the behavior's).")] = None,
    behavior: Annotated[str | None, typer.Option(
        help="Registered behavior whose probe metrics to use.")] = None,
    k: Annotated[int, typer.Option(min=1, help="Latents to keep.")] = DEFAULT_K,
    splits: Annotated[int, typer.Option(min=2, help="Trajectory splits.")] = DEFAULT_SPLITS,
    combine: Annotated[str, typer.Option(
        help="mean (top K of the averaged score) or per_metric (each metric's best in turn)."
    )] = "mean",
) -> None:
    """Score every latent with the split-stable Pearson score and keep K of them."""
    from clae_sdk.cli.options import check_choice
    from clae_sdk.plugins import get_registry
    from clae_sdk.probe import COMBINE

    check_choice(combine, list(COMBINE), "--combine")
    if not metric:
        if behavior is None:
            raise typer.BadParameter("give --metric (repeatable) or --behavior NAME",
                                     param_hint="--metric")
        registry = get_registry()
        check_choice(behavior, registry.names("behaviors"), "--behavior")
        metric = list(registry.get("behaviors", behavior).probe_metrics)
    result = probe_dataset(ActivationDataset.load(activations), load_sae(sae), metric, k,
                           splits, combine=combine)
    result.save(out)
    top = ", ".join(f"{j} ({result.scores[j]:.3f})" for j in result.selected)
    print(f"selected latents (score): {top}\nsaved {out}")
