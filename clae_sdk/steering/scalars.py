"""Per-update training scalars: one CSV row per PPO update, and a figure of them."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from clae_sdk.atomic import atomic_write  # noqa: E402

COLUMNS = ("update", "global_step", "episodic_return", "value_loss", "policy_loss", "entropy",
           "approx_kl", "clipfrac", "explained_variance", "sps", "lr")


def _line(row: dict[str, float]) -> list[str]:
    return [repr(float(row[c])) if c not in ("update", "global_step", "sps") else str(int(row[c]))
            for c in COLUMNS]


def write_scalars(path: str | Path, history: list[dict[str, float]]) -> Path:
    """Write the header and every row of ``history`` to ``path`` (atomically)."""
    def write(tmp: Path) -> None:
        with tmp.open("w", newline="") as fh:
            out = csv.writer(fh)
            out.writerow(COLUMNS)
            out.writerows(_line(row) for row in history)

    return atomic_write(path, write)


def append_scalars(path: str | Path, row: dict[str, float]) -> None:
    """Append one row to a CSV started by :func:`write_scalars`."""
    with Path(path).open("a", newline="") as fh:
        csv.writer(fh).writerow(_line(row))


def read_scalars(path: str | Path) -> list[dict[str, float]]:
    """The rows of a scalars CSV as floats (``nan`` where a value was undefined)."""
    with Path(path).open(newline="") as fh:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def plot_scalars(history: list[dict[str, float]], path: str | Path) -> Path:
    """One panel per scalar against ``global_step``, as a PNG."""
    names = [c for c in COLUMNS if c not in ("update", "global_step")]
    cols = 3
    rows = math.ceil(len(names) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False)
    steps = [row["global_step"] for row in history]
    for ax, name in zip(axes.flat, names, strict=False):
        ax.plot(steps, [row[name] for row in history], marker="." if len(steps) < 50 else None)
        ax.set(title=name, xlabel="global step")
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    fig.tight_layout()
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=100, format="png"))
    plt.close(fig)
    return Path(path)
