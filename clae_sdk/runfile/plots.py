"""The figures of a run: SAE training curves, probe scores, and the methods' metrics."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from clae_sdk.steering.scalars import panel_grid, plot_scalars, save_figure


def plot_sae_history(history: Sequence[dict[str, float]], path: Path) -> Path:
    """Every logged SAE training scalar against the step."""
    names = [k for k in history[0] if k != "step"]
    return plot_scalars(list(history), path, x="step", names=names)


def plot_probe_scores(scores: Sequence[float], selected: Sequence[int], path: Path) -> Path:
    """Each latent's split-stable score; the selected latents highlighted."""
    fig, (ax,) = panel_grid(1)
    fig.set_size_inches(max(6.0, 0.08 * len(scores)), 3)
    chosen = set(selected)
    colors = ["tab:orange" if j in chosen else "tab:blue" for j in range(len(scores))]
    ax.bar(range(len(scores)), scores, color=colors)
    ax.set(xlabel="latent", ylabel="S_j",
           title=f"probe scores (selected: {', '.join(map(str, selected))})")
    return save_figure(fig, path)


def plot_methods(rows: Sequence[dict[str, Any]], columns: Sequence[str], path: Path) -> Path:
    """One bar panel per Table (a) column, one bar per method."""
    fig, axes = panel_grid(len(columns))
    methods = [row["method"] for row in rows]
    for ax, column in zip(axes, columns, strict=True):
        ax.bar(methods, [math.nan if row.get(column) is None else row[column] for row in rows])
        ax.set(title=column)
        ax.tick_params(axis="x", labelrotation=30)
    return save_figure(fig, path)
