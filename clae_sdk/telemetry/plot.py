"""A static picture of a recording: top-down trajectories and per-robot time series."""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable
from pathlib import Path

from matplotlib.figure import Figure
from matplotlib.patches import Circle, Wedge

from clae_sdk.telemetry.schema import ROOM
from clae_sdk.telemetry.snapshot import edit_magnitude, norm
from clae_sdk.telemetry.subscriber import TelemetryMessage

SERIES = (("speed", "speed (m/s)"), ("goal_distance", "goal distance (m)"),
          ("edit", "edit magnitude"))


def plot_recording(messages: Iterable[TelemetryMessage], out: str | Path, env: int = 0) -> int:
    """Draw the robots of ``env`` into a PNG at ``out``; returns the number of robots drawn.

    Left: the room seen from above with obstacles, camera footprints, trajectories (start
    dot, end ring) and goals. Right: speed, goal distance and edit magnitude over sim time
    (a new episode starts a new line).
    """
    tracks: dict[tuple[str, int], dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    world = None
    for msg in messages:
        p = msg.payload
        if p.get("env", 0) != env:
            continue
        if msg.kind == "world":
            world = p
        elif msg.kind == "state":
            track = tracks[(msg.run, p["robot"])]
            if track["t"] and p["t"] < track["t"][-1]:  # next episode: break the lines
                for name in ("t", "x", "y", "gx", "gy", *(s for s, _ in SERIES)):
                    track[name].append(math.nan)
            track["t"].append(p["t"])
            track["x"].append(p["pos"][0])
            track["y"].append(p["pos"][1])
            track["gx"].append(p["goal"][0])
            track["gy"].append(p["goal"][1])
            track["speed"].append(norm(p["vel"]))
            track["goal_distance"].append(
                norm([a - b for a, b in zip(p["pos"], p["goal"], strict=True)]))
            track["edit"].append(edit_magnitude(p["gains"], p["offsets"]))
    fig = Figure(figsize=(14, 7), layout="constrained")
    grid = fig.add_gridspec(len(SERIES), 2, width_ratios=(1, 1.2))
    top = fig.add_subplot(grid[:, 0])
    _draw_map(top, world)
    series_axes = [fig.add_subplot(grid[i, 1]) for i in range(len(SERIES))]
    for index, ((run, robot), track) in enumerate(sorted(tracks.items())):
        color = f"C{index % 10}"
        label = f"cf{robot}" if len({r for r, _ in tracks}) == 1 else f"{run}/cf{robot}"
        top.plot(track["x"], track["y"], color=color, lw=1.2, label=label)
        finite = [i for i, x in enumerate(track["x"]) if not math.isnan(x)]
        if finite:
            first, last = finite[0], finite[-1]
            top.plot(track["x"][first], track["y"][first], "o", color=color, ms=4)
            top.plot(track["x"][last], track["y"][last], "o", mfc="none", color=color, ms=8)
            top.plot(track["gx"][last], track["gy"][last], "x", color=color, ms=8, mew=2)
        for ax, (name, _) in zip(series_axes, SERIES, strict=True):
            ax.plot(track["t"], track[name], color=color, lw=1)
    for ax, (_, title) in zip(series_axes, SERIES, strict=True):
        ax.set_ylabel(title)
        ax.grid(alpha=0.3)
    series_axes[-1].set_xlabel("sim time (s)")
    if tracks:
        top.legend(loc="upper right", fontsize=7, ncols=2)
    fig.suptitle(f"CLAE telemetry, env {env}: {len(tracks)} robots")
    fig.savefig(out, dpi=100)
    return len(tracks)


def _draw_map(ax, world: dict | None) -> None:
    room = (world or {}).get("room", ROOM)
    (x0, x1), (y0, y1) = room[0], room[1]
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(alpha=0.3)
    if world is None:
        return
    for x, y, *_ in world.get("obstacles", []):
        ax.add_patch(Circle((x, y), world.get("obstacle_radius", 0.3), color="0.55"))
    radius = world.get("camera_radius", 2.5)
    for x, y, fx, fy in world.get("cameras", []):
        ax.add_patch(Circle((x, y), radius, color="orange", alpha=0.12))
        facing = math.degrees(math.atan2(fy, fx))
        ax.add_patch(Wedge((x, y), radius, facing - 90, facing + 90, color="orange", alpha=0.2))
        ax.plot(x, y, "^", color="darkorange", ms=8)
