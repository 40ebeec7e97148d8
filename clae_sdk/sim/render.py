"""Top-down pictures of a recorded episode: a PNG with speed-coloured tracks, optional GIF.

Obstacles are grey discs, starts ``o``, goals ``x``, cameras a shaded half-disc of their
surveillance radius facing their direction, new collisions red crosses. Uses matplotlib's
Agg backend (no display needed); the GIF uses matplotlib's Pillow writer.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.patches import Circle, Rectangle, Wedge  # noqa: E402

from clae_sdk.sim.rollout import Record  # noqa: E402

ROOM = (-5.0, 5.0)


def _draw_world(ax, record: Record, env: int) -> None:
    lo, hi = ROOM
    ax.add_patch(Rectangle((lo, lo), hi - lo, hi - lo, fill=False, lw=1.0, color="0.3"))
    radius = float(record["obstacle_radius"])
    for x, y in record["obstacles"][env]:
        ax.add_patch(Circle((x, y), radius, color="0.6", zorder=1))
    if "cameras" in record:
        reach = float(record["camera_radius"])
        for x, y, fx, fy in record["cameras"][env]:
            facing = math.degrees(math.atan2(fy, fx))
            ax.add_patch(Wedge((x, y), reach, facing - 90, facing + 90, color="tab:orange",
                               alpha=0.2, zorder=0))
            ax.plot([x], [y], marker="^", color="tab:orange", ms=8, zorder=3)
    starts, goals = record["starts"][env], record["goals"][env]
    ax.scatter(starts[:, 0], starts[:, 1], marker="o", facecolors="none", edgecolors="k",
               s=40, zorder=4, label="start")
    ax.scatter(goals[:, 0], goals[:, 1], marker="x", color="k", s=40, zorder=4, label="goal")
    ax.set_xlim(lo - 0.2, hi + 0.2)
    ax.set_ylim(lo - 0.2, hi + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")


def _title(record: Record, env: int) -> str:
    success = record["success"][env]
    free = bool(record["collision_free"][env])
    return (f"{record['scenario']}  seed {int(record['seed'])}  episode "
            f"{int(record['episode'][env])}  env {env}: {int(success.sum())}/{success.size} "
            f"success, {'collision-free' if free else 'collision'}")


def render_png(record: Record, path: str | Path, env: int = 0) -> Path:
    """Write the top-down picture of env ``env`` of ``record`` to ``path``."""
    pos = record["positions"][:, env]  # [T+1, N, 3]
    speed = np.linalg.norm(record["velocities"][:, env], axis=-1)
    fig, ax = plt.subplots(figsize=(7, 6.4), dpi=110)
    _draw_world(ax, record, env)
    segments = np.stack([pos[:-1, :, :2], pos[1:, :, :2]], axis=2)  # [T, N, 2, 2]
    colors = 0.5 * (speed[:-1] + speed[1:])
    lines = LineCollection(segments.reshape(-1, 2, 2), cmap="viridis", linewidths=1.5,
                           zorder=2)
    lines.set_array(colors.reshape(-1))
    ax.add_collection(lines)
    fig.colorbar(lines, ax=ax, label="speed (m/s)")
    hits = record["drone_collisions"][:, env] | record["obstacle_collisions"][:, env]
    t_idx, d_idx = np.nonzero(hits)
    if t_idx.size:
        where = pos[t_idx + 1, d_idx]
        ax.scatter(where[:, 0], where[:, 1], marker="X", color="tab:red", s=50, zorder=5,
                   label="collision")
    ax.legend(loc="upper right", fontsize=7)
    ax.set_title(_title(record, env), fontsize=8)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def render_gif(record: Record, path: str | Path, env: int = 0, fps: int = 10) -> Path:
    """Write an animated top-down GIF (``fps`` frames per simulated second) of env ``env``."""
    pos = record["positions"][:, env]
    stride = max(1, round(1.0 / (fps * float(record["dt"]))))
    frames = range(0, pos.shape[0], stride)
    fig, ax = plt.subplots(figsize=(5, 5), dpi=80)
    _draw_world(ax, record, env)
    trails = [ax.plot([], [], lw=1, color="tab:blue", alpha=0.6)[0] for _ in range(pos.shape[1])]
    dots = ax.scatter(pos[0, :, 0], pos[0, :, 1], color="tab:blue", s=20, zorder=5)
    clock = ax.text(0.02, 0.97, "", transform=ax.transAxes, va="top", fontsize=8)

    def draw(t: int):
        for i, trail in enumerate(trails):
            trail.set_data(pos[:t + 1, i, 0], pos[:t + 1, i, 1])
        dots.set_offsets(pos[t, :, :2])
        clock.set_text(f"t = {t * float(record['dt']):.1f} s")
        return [*trails, dots, clock]

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    FuncAnimation(fig, draw, frames=frames, blit=False).save(path, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return path
