"""``clae sae train|eval``: train an SAE basis on an activation dataset and measure it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from clae_sdk.cli.options import check_choice, parse_params
from clae_sdk.dataset import ActivationDataset
from clae_sdk.device import resolve_device
from clae_sdk.sae import SAETrainConfig, load_sae
from clae_sdk.sae.fit import DEFAULT_ARCHITECTURE, DEFAULT_D_SAE
from clae_sdk.sae.metrics import sae_report

app = typer.Typer(help="Train and evaluate SAE bases.", no_args_is_help=True)

Activations = Annotated[Path, typer.Option(help="Activation dataset (.safetensors).")]


def _print_report(report: dict[str, float], as_json: bool) -> None:
    if as_json:
        print(json.dumps(report))
        return
    table = Table(title="SAE")
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in report.items():
        table.add_row(key, f"{value:.4f}" if isinstance(value, float) else str(value))
    Console().print(table)


@app.command()
def train(
    activations: Activations,
    out: Annotated[Path, typer.Option(metavar="DIR", help="Output directory for the SAE.")],
    architecture: Annotated[str, typer.Option(help="Registered SAE basis.")
                            ] = DEFAULT_ARCHITECTURE,
    d_sae: Annotated[int, typer.Option(help="Number of latents.")] = DEFAULT_D_SAE,
    param: Annotated[
        list[str] | None, typer.Option(help="Basis config KEY=VALUE, repeatable.")
    ] = None,
    steps: Annotated[int, typer.Option(min=1)] = 5000,
    batch_size: Annotated[int, typer.Option(min=1)] = 1024,
    lr: Annotated[float, typer.Option(min=0.0)] = 1e-3,
    l1_warm_up_steps: Annotated[int, typer.Option(min=0)] = 500,
    downstream_weight: Annotated[float, typer.Option(
        min=0.0, help="Weight of the action-matching term ||G(x_hat) - G(x)||^2 (uses the "
        "dataset's policy).")] = 0.0,
    seed: int = 0,
    device: Annotated[str, typer.Option(help="cpu, cuda or auto.")] = "cpu",
    as_json: Annotated[bool, typer.Option("--json", help="Print metrics as JSON.")] = False,
) -> None:
    """Train an SAE basis on recorded activations and save it to OUT."""
    from clae_sdk.plugins import get_registry
    from clae_sdk.sae.fit import fit_sae, new_sae, write_sae_dir

    registry = get_registry()
    check_choice(architecture, registry.names("sae_bases"), "--architecture")
    cls = registry.get("sae_bases", architecture)
    data = ActivationDataset.load(activations)
    params = parse_params(cls.config_class, param or [])
    sae = new_sae(architecture, data.activations.shape[-1], d_sae, params, seed,
                  resolve_device(device))
    cfg = SAETrainConfig(steps=steps, batch_size=batch_size, lr=lr,
                         l1_warm_up_steps=l1_warm_up_steps, seed=seed,
                         downstream_weight=downstream_weight)
    history, report = fit_sae(sae, data.activations, cfg, str(activations),
                              progress=not as_json, metadata=data.metadata)
    write_sae_dir(sae, out, history, report)
    _print_report({"saved": str(out), **report} if as_json else report, as_json)


@app.command("eval")
def evaluate(
    sae: Annotated[Path, typer.Option(help="SAE directory.")],
    activations: Activations,
    as_json: Annotated[bool, typer.Option("--json", help="Print metrics as JSON.")] = False,
) -> None:
    """Explained variance, L0 and dead latents of an SAE on an activation dataset."""
    basis = load_sae(sae)
    data = ActivationDataset.load(activations)
    _print_report(sae_report(basis, data.activations), as_json)
