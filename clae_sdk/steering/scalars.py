"""Per-update training scalars: one CSV row per PPO update, and a figure of them."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from clae_sdk.atomic import atomic_write  # noqa: E402

COLUMNS = ("update", "global_step", "episodic_return", "step_reward", "value_loss",
           "policy_loss", "entropy", "approx_kl", "clipfrac", "explained_variance", "sps", "lr")
INTEGER_COLUMNS = frozenset({"update", "global_step", "sps", "window"})


def _line(row: dict[str, float], columns: Sequence[str]) -> list[str]:
    return [str(int(row[c])) if c in INTEGER_COLUMNS else repr(float(row[c])) for c in columns]


def write_scalars(path: str | Path, history: list[dict[str, float]],
                  columns: Sequence[str] = COLUMNS) -> Path:
    """Write the header ``columns`` (default: PPO's) and every row of ``history`` to
    ``path`` (atomically)."""
    def write(tmp: Path) -> None:
        with tmp.open("w", newline="") as fh:
            out = csv.writer(fh)
            out.writerow(columns)
            out.writerows(_line(row, columns) for row in history)

    return atomic_write(path, write)


def append_scalars(path: str | Path, row: dict[str, float]) -> None:
    """Append one row to a CSV of PPO's columns started by :func:`write_scalars`."""
    with Path(path).open("a", newline="") as fh:
        csv.writer(fh).writerow(_line(row, COLUMNS))


def read_scalars(path: str | Path) -> list[dict[str, float]]:
    """The rows of a scalars CSV as floats (``nan`` where a value was undefined)."""
    with Path(path).open(newline="") as fh:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def panel_grid(count: int, cols: int = 3) -> tuple[Any, list[Any]]:
    """A figure of ``count`` panels, ``cols`` per row (unused ones hidden), and the panels."""
    cols = max(1, min(cols, count))
    rows = max(1, math.ceil(count / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False)
    for ax in list(axes.flat)[count:]:
        ax.set_visible(False)
    return fig, list(axes.flat)[:count]


def save_figure(fig: Any, path: str | Path) -> Path:
    """Lay ``fig`` out, write it to ``path`` as a PNG (atomically) and close it."""
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=100, format="png"))
    plt.close(fig)
    return Path(path)


def plot_scalars(history: list[dict[str, float]], path: str | Path, x: str = "global_step",
                 names: list[str] | None = None) -> Path:
    """One panel per scalar (default: the PPO columns) against ``x``, as a PNG."""
    names = names or [c for c in COLUMNS if c not in ("update", "global_step")]
    fig, axes = panel_grid(len(names))
    steps = [row[x] for row in history]
    for ax, name in zip(axes, names, strict=True):
        ax.plot(steps, [row.get(name, math.nan) for row in history],
                marker="." if len(steps) < 50 else None)
        ax.set(title=name, xlabel=x.replace("_", " "))
    return save_figure(fig, path)
