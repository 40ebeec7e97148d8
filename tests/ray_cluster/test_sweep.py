"""``clae sweep RUN.toml --grid ... --ray ADDRESS``: every point and the base as Ray tasks,
one table with each point's run directory, and the choice under the base's CF / SR
limits."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from ray_helpers import numbers

pytest.importorskip("ray")


def test_a_sweep_runs_its_grid_and_picks_the_best_within_the_limits(cluster, baseline,
                                                                    tmp_path, capsys):
    from clae_sdk.cli import main
    from clae_sdk.steering.sweep import CF_TOLERANCE, SR_TOLERANCE

    shared = baseline / "clae"
    run = tmp_path / "scalar.toml"
    run.write_text(f'[run]\nthreads = 1\n[collect]\npath = "{shared}/activations.safetensors"'
                   f'\n[sae]\npath = "{shared}/sae"\n[probe]\npath = "{shared}/probe.json"\n'
                   '[steer]\nbehavior = "velocity"\n[eval]\nmethods = ["fixed-scalar"]\n'
                   'episodes = 4\n')
    out = tmp_path / "sweep"
    assert main(["sweep", str(run), "--quick", "--grid", "eval.alpha=0.0,1.0,-2.0",
                 "--grid", "run.seed=0,1", "--out", str(out), "--ray", cluster.address]) == 0
    printed = capsys.readouterr().out
    table = json.loads((out / "sweep.json").read_text())
    assert (table["method"], table["metric"]) == ("fixed-scalar", "velocity_error")
    rows = table["rows"]
    assert [(r["point"], r["eval.alpha"], r["run.seed"]) for r in rows] == [
        ("p0", "0.0", "0"), ("p1", "0.0", "1"), ("p2", "1.0", "0"), ("p3", "1.0", "1"),
        ("p4", "-2.0", "0"), ("p5", "-2.0", "1")]
    for row in rows:  # each row is its point's own evaluation, in its own run directory
        assert Path(row["run_dir"]) == out / row["point"]
        result = numbers(out / row["point"] / "eval" / "fixed-scalar.json")
        assert {k: row[k] for k in result} == result
        assert json.loads((out / row["point"] / "eval" / "fixed-scalar.json").read_text())[
            "config"]["alpha"] == float(row["eval.alpha"])
    assert rows[0]["velocity_error"] == rows[1]["velocity_error"]  # the seed changes nothing
    base = numbers(out / "base" / "eval" / "base.json")
    assert table["base"]["collision_free_rate"] == base["collision_free_rate"]

    def feasible(r):
        return (r["collision_free_rate"] >= base["collision_free_rate"] - CF_TOLERANCE - 1e-12
                and r["success_rate"] >= base["success_rate"] - SR_TOLERANCE - 1e-12)

    ok = [r for r in rows if feasible(r) and math.isfinite(r["velocity_error"])]
    chosen = next(r for r in rows if r["point"] == table["chosen"])
    assert table["feasible"] == bool(ok)
    if ok:
        assert chosen in ok
        assert chosen["velocity_error"] == min(r["velocity_error"] for r in ok)
    assert f"chosen: {table['chosen']}" in printed
    assert f"**{table['chosen']}** (chosen)" in (out / "sweep.md").read_text()
