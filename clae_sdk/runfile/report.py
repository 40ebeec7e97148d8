"""The end of a run: ``metrics.json`` and the plots, read back from the stage outputs (so a
resumed run reports the stages it skipped as well)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from clae_sdk.runfile.context import RunContext


def _json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _steer_summary(ctx: RunContext) -> dict[str, Any] | None:
    from clae_sdk.steering.scalars import read_scalars

    scalars = ctx.steer_dir / "scalars.csv"
    if not scalars.is_file():
        return None
    rows = read_scalars(scalars)
    return {"updates": len(rows), "last": rows[-1] if rows else None}


def _results(ctx: RunContext) -> list[dict[str, Any]]:
    found = (_json(ctx.paths.eval(m)) for m in ctx.cfg.eval.methods)
    return [r for r in found if r is not None]


def _plots(ctx: RunContext, sae_history: Any, probe: Any, results: list[dict[str, Any]]
           ) -> list[str]:
    from clae_sdk.runfile.plots import plot_methods, plot_probe_scores, plot_sae_history
    from clae_sdk.steering.table import table_rows

    plots = ctx.paths.plots
    made = []
    if sae_history:
        made.append(plot_sae_history(sae_history, plots / "sae_history.png"))
    if probe:
        made.append(plot_probe_scores(probe["scores"], probe["selected"],
                                      plots / "probe_scores.png"))
    if results:
        columns, rows = table_rows(results)
        made.append(plot_methods(rows, columns, plots / "eval.png"))
    return [str(p) for p in made]


def write_report(ctx: RunContext, stages: dict[str, Any]) -> dict[str, Any]:
    """Write and return the summary: artifacts, stage statuses, SAE quality, the probe's
    selection, the last PPO update, every method's metrics; and the plots."""
    from clae_sdk.atomic import atomic_write_text
    from clae_sdk.steering.table import RESULT_FIELDS

    probe = _json(ctx.probe_file)
    results = _results(ctx)
    summary = {
        "run": ctx.cfg.run.name,
        "config": str(ctx.paths.config),
        "artifacts": {"activations": str(ctx.activations), "sae": str(ctx.sae_dir),
                      "probe": str(ctx.probe_file),
                      "steer": str(ctx.steer_dir) if "steer" in stages else None},
        "stages": stages,
        "sae": _json(ctx.sae_dir / "metrics.json"),
        "probe": None if probe is None else {
            "selected": probe["selected"], "k": probe["k"], "n_splits": probe["n_splits"],
            "scores": [probe["scores"][j] for j in probe["selected"]]},
        "steer": _steer_summary(ctx),
        "eval": {r["method"]: {k: v for k, v in r.items() if k not in RESULT_FIELDS}
                 for r in results},
    }
    summary["plots"] = _plots(ctx, _json(ctx.sae_dir / "history.json"), probe, results)
    atomic_write_text(ctx.paths.metrics, json.dumps(summary, indent=2) + "\n")
    return summary
