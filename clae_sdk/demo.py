"""``clae demo BEHAVIOR``: the shipped CLAE steering policy against the base policy.

Evaluates both methods on the same deterministic episodes (the conventions of
:mod:`clae_sdk.steering.evaluate`), then replays the first episode of each with a
recorder and draws, into the output directory:

* ``top_down.png`` (``top_down_<scenario>.png`` for each of a behavior's
  ``demo_scenarios``, formation: ``square_to_square`` and ``random_to_square``): both runs
  of that episode from above, the behavior's first metric in the titles. Tracks are
  coloured by ``|v - v*|`` for a behavior with a reference velocity (velocity), else by
  formation group in a world with groups (formation), else by speed (stealth, with the
  cameras' zones drawn);
* ``velocity_traces.png`` (velocity): v_x, v_y, v_z of two robots over time, the
  reference ``v*`` against the base policy and the steered one;
* ``metrics.json``: the metrics of both methods (formation: per scenario).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from matplotlib.collections import LineCollection  # noqa: E402
from matplotlib.colors import Colormap, ListedColormap  # noqa: E402
from matplotlib.patches import Circle, Rectangle, Wedge  # noqa: E402

from clae_sdk.behavior import Behavior, behavior_generator, reset_behavior  # noqa: E402
from clae_sdk.eval import DEFAULT_SEED  # noqa: E402
from clae_sdk.metrics import GENERAL_METRICS  # noqa: E402
from clae_sdk.sim.core import Simulator  # noqa: E402
from clae_sdk.steering.methods import SteeringMethod  # noqa: E402
from clae_sdk.steering.scalars import save_figure  # noqa: E402
from clae_sdk.steering.table import RESULT_FIELDS  # noqa: E402

TRACE_ROBOTS = (0, 1)
METHOD_COLORS = {"base": "tab:blue", "clae": "tab:red"}
GROUP_LABEL = "formation group"


@torch.no_grad()
def record_episode(method: SteeringMethod, behavior: Behavior, scenario: str, seed: int,
                   batch: int, num_drones: int = 8, episode_seconds: float = 15.0
                   ) -> dict[str, Any]:
    """The evaluation's first episode (env 0 of its first batch of ``batch`` envs, the
    same world and references): positions, velocities (and, for a behavior with
    ``reference_velocity``, the reference) ``[T + 1, N, 3]`` and the world."""
    sim = Simulator(batch, num_drones, scenario, noise=False, seed=seed,
                    episode_seconds=episode_seconds)
    context = reset_behavior(behavior, sim.state, sim.world, behavior_generator(seed))
    method.start(sim, behavior, context)
    reference = getattr(behavior, "reference_velocity", None)
    rows: dict[str, list[np.ndarray]] = {"pos": [], "vel": [], **({"ref": []} if reference else {})}

    def keep() -> None:
        state = sim.state
        rows["pos"].append(state.pos[0].cpu().numpy().copy())
        rows["vel"].append(state.vel[0].cpu().numpy().copy())
        if reference is not None:
            rows["ref"].append(reference(state, context)[0].cpu().numpy().copy())

    keep()
    for _ in range(sim.config.episode_steps):
        sim.step(method.actions(sim.obs, sim.state, context))
        keep()
    world = sim.world
    return {"dt": sim.config.episode_seconds / sim.config.episode_steps,
            **{k: np.stack(v) for k, v in rows.items()},
            "obstacles": world.obstacles[0].cpu().numpy(),
            "radius": float(world.obstacle_radius),
            "starts": world.starts[0].cpu().numpy(), "goals": world.goals[0].cpu().numpy(),
            "cameras": None if world.cameras is None else world.cameras[0].cpu().numpy(),
            "camera_radius": float(world.camera_radius),
            "groups": None if world.groups is None else world.groups.cpu().numpy()}


def plot_traces(records: dict[str, dict[str, Any]], path: Path) -> Path:
    """Per-axis velocity of :data:`TRACE_ROBOTS`: reference, then each method."""
    fig, axes = plt.subplots(3, len(TRACE_ROBOTS), figsize=(6 * len(TRACE_ROBOTS), 7),
                             sharex=True, squeeze=False)
    first = next(iter(records.values()))
    time = np.arange(first["vel"].shape[0]) * first["dt"]
    for col, robot in enumerate(TRACE_ROBOTS):
        for row, axis in enumerate("xyz"):
            ax = axes[row][col]
            ax.plot(time, first["ref"][:, robot, row], color="k", lw=1.5, ls="--",
                    label="reference v*")
            for name, record in records.items():
                ax.plot(time, record["vel"][:, robot, row], lw=1.0, label=name,
                        color=METHOD_COLORS.get(name))
            ax.set_ylabel(f"v_{axis} (m/s)")
            if row == 0:
                ax.set_title(f"robot {robot}")
            if row == 2:
                ax.set_xlabel("time (s)")
    axes[0][0].legend(fontsize=8)
    return save_figure(fig, path)


def track_colours(records: dict[str, dict[str, Any]]
                  ) -> tuple[dict[str, np.ndarray], str | Colormap, str, tuple[float, float]]:
    """Per-method ``[T + 1, N]`` values to colour the tracks by, the colour map, its label
    and limits: ``|v - v*|`` where the records have a reference, else the formation group
    where the world has groups, else the speed."""
    first = next(iter(records.values()))
    if "ref" in first:
        values = {k: np.linalg.norm(r["vel"] - r["ref"], axis=-1) for k, r in records.items()}
        top = max(float(np.percentile(v, 99)) for v in values.values())
        return values, "magma_r", "|v - v*| (m/s)", (0.0, top)
    if first["groups"] is not None:
        values = {k: np.broadcast_to(r["groups"], r["pos"].shape[:2]).astype(float)
                  for k, r in records.items()}
        count = int(first["groups"].max()) + 1
        return values, ListedColormap(plt.cm.tab10.colors[:count]), GROUP_LABEL, (
            -0.5, count - 0.5)
    values = {k: np.linalg.norm(r["vel"], axis=-1) for k, r in records.items()}
    top = max(float(np.percentile(v, 99)) for v in values.values())
    return values, "viridis", "speed (m/s)", (0.0, top)


def draw_cameras(ax, record: dict[str, Any]) -> None:
    """Each camera's zone (disc and facing half-plane: a half-disc) and the camera."""
    if record["cameras"] is None:
        return
    reach = record["camera_radius"]
    for x, y, fx, fy in record["cameras"]:
        facing = float(np.degrees(np.arctan2(fy, fx)))
        ax.add_patch(Wedge((x, y), reach, facing - 90.0, facing + 90.0, color="tab:orange",
                           alpha=0.18, lw=0))
        ax.plot([x], [y], marker="s", color="tab:orange")


def plot_top_down(records: dict[str, dict[str, Any]], path: Path,
                  metric: tuple[str, dict[str, float]] | None = None) -> Path:
    """One panel per method: tracks (coloured as :func:`track_colours` says), obstacles,
    cameras, starts, goals; ``metric`` (name, value per method) goes in the titles."""
    fig, axes = plt.subplots(1, len(records), figsize=(6.5 * len(records), 6), squeeze=False)
    values, cmap, label, limits = track_colours(records)
    for ax, (name, record) in zip(axes[0], records.items(), strict=True):
        ax.add_patch(Rectangle((-5, -5), 10, 10, fill=False, color="0.3"))
        draw_cameras(ax, record)
        for x, y in record["obstacles"][:, :2]:
            ax.add_patch(Circle((x, y), record["radius"], color="0.6"))
        pos, value = record["pos"], values[name]
        segments = np.stack([pos[:-1, :, :2], pos[1:, :, :2]], axis=2).reshape(-1, 2, 2)
        lines = LineCollection(segments, cmap=cmap, linewidths=1.6)
        lines.set_array(0.5 * (value[:-1] + value[1:]).reshape(-1))
        lines.set_clim(*limits)
        ax.add_collection(lines)
        ax.scatter(*record["starts"][:, :2].T, marker="o", facecolors="none", edgecolors="k")
        ax.scatter(*record["goals"][:, :2].T, marker="x", color="k")
        title = name if metric is None else f"{name}: {metric[0]} {metric[1][name]:.3f}"
        ax.set(xlim=(-5.2, 5.2), ylim=(-5.2, 5.2), aspect="equal", xlabel="x (m)",
               ylabel="y (m)", title=title)
        bar = fig.colorbar(lines, ax=ax, label=label, shrink=0.8)
        if label == GROUP_LABEL:
            bar.set_ticks(range(int(limits[1] + 0.5)))
    return save_figure(fig, path)


def behavior_demo(behavior_name: str, out: Path, episodes: int = 32, seed: int = DEFAULT_SEED,
                  progress: bool = True, seconds: float = 15.0) -> dict[str, Any]:
    """Evaluate base and the shipped CLAE policy of ``behavior_name`` on each demo
    scenario, draw the first episode; the metrics (``{method: ...}``, or
    ``{scenario: {method: ...}}`` for several scenarios)."""
    from clae_sdk.shipping import with_shipped
    from clae_sdk.steering.method_specs import MethodSpec

    return comparison_figures(behavior_name, with_shipped(MethodSpec("clae"), behavior_name),
                              out, episodes, seed, progress, seconds)


def comparison_figures(behavior_name: str, clae: Any, out: Path, episodes: int = 32,
                       seed: int = DEFAULT_SEED, progress: bool = True,
                       seconds: float = 15.0) -> dict[str, Any]:
    """:func:`behavior_demo` for the CLAE method ``clae`` (a ``MethodSpec``: the shipped
    policy's, or a run's): the figures and ``metrics.json`` into ``out``, the metrics."""
    from clae_sdk.steering.evaluate import resolve_behavior
    from clae_sdk.steering.method_specs import MethodSpec, build_method, evaluate_spec

    behavior = resolve_behavior(behavior_name)
    specs = {"base": MethodSpec("base"), "clae": clae}
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    scenarios = behavior.demo_scenarios or (behavior.scenario,)
    all_results = {}
    for scenario in scenarios:
        results = {name: evaluate_spec(spec, behavior, episodes, seed, batch=episodes,
                                       scenario=scenario, episode_seconds=seconds,
                                       progress=progress)
                   for name, spec in specs.items()}
        records = {name: record_episode(build_method(spec, behavior)[0], behavior, scenario,
                                        seed, batch=episodes, episode_seconds=seconds)
                   for name, spec in specs.items()}
        names = [k for k, v in results["base"].items()  # the behavior's metrics, first one
                 if k not in GENERAL_METRICS and k not in RESULT_FIELDS
                 and isinstance(v, int | float)]
        metric = (names[0], {n: r[names[0]] for n, r in results.items()}) if names else None
        stem = "top_down" if len(scenarios) == 1 else f"top_down_{scenario}"
        plot_top_down(records, out / f"{stem}.png", metric)
        if "ref" in next(iter(records.values())):
            plot_traces(records, out / "velocity_traces.png")
        all_results[scenario] = results
    results = all_results if len(scenarios) > 1 else all_results[scenarios[0]]
    (out / "metrics.json").write_text(json.dumps(results, indent=2) + "\n")
    return results
