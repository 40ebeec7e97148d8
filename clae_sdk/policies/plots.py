"""Training-curve figure of the base-policy recipe."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot_training(history: list[dict[str, float]], path: str | Path) -> Path:
    """Imitation loss and evaluation CF / SR per DAgger iteration, as a PNG."""
    its = [row["iteration"] for row in history]
    fig, (ax_loss, ax_eval) = plt.subplots(1, 2, figsize=(10, 4))
    ax_loss.semilogy(its, [row["loss"] for row in history], marker="o")
    ax_loss.set(xlabel="DAgger iteration", ylabel="imitation MSE", title="loss")
    ax_eval.plot(its, [row["collision_free_rate"] for row in history], marker="o", label="CF")
    ax_eval.plot(its, [row["success_rate"] for row in history], marker="s", label="SR")
    ax_eval.set(xlabel="DAgger iteration", ylim=(0, 1.02), title="deterministic evaluation")
    ax_eval.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)
