"""``clae reproduce velocity --quick --ray ADDRESS`` on a two-node cluster makes what
``--jobs 1`` makes in one process: the same table and the same steering actors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from ray_helpers import log_headers, numbers

pytest.importorskip("ray")

RUNS = ["clae", "multiplicative", "fixed_scalar", "linear_probe", "base"]


def test_quick_reproduce_on_two_nodes_equals_one_process(cluster, baseline, tmp_path, capsys):
    from clae_sdk.cli import main

    out = tmp_path / "velocity"
    assert main(["reproduce", "velocity", "--quick", "--ray", cluster.address,
                 "--out", str(out)]) == 0
    assert "Table (a): velocity" in capsys.readouterr().out
    assert (json.loads((out / "table_a.json").read_text())["rows"]
            == json.loads((baseline / "table_a.json").read_text())["rows"])
    evals = sorted(p.relative_to(baseline) for p in baseline.glob("*/eval/*.json"))
    assert len(evals) == 6
    for path in evals:
        assert numbers(out / path) == numbers(baseline / path), path
    for run in ("clae", "multiplicative"):
        actor = Path(run) / "steer" / "actor" / "actor.safetensors"
        assert (out / actor).read_bytes() == (baseline / actor).read_bytes()
    # every stage was a task on the cluster, and the two nodes both ran some
    nodes = {line.split(", node ")[1].split(",")[0] for run in RUNS
             for line in log_headers(out / run)}
    assert len(nodes) == 2 and "-" not in nodes
    # the first run's shared stages first, then the rest, as without Ray
    first, then = json.loads((out / "clae" / "stages.json").read_text())["invocations"]
    assert list(first["stages"]) == ["collect", "sae", "probe"]
    assert [(k, v["status"]) for k, v in then["stages"].items()] == [
        ("collect", "skipped"), ("sae", "skipped"), ("probe", "skipped"), ("steer", "done"),
        ("eval:sae", "done"), ("eval:clae", "done")]


def test_a_failing_stage_is_named_with_its_run_log_and_worker(cluster, tmp_path, capsys):
    from clae_sdk.cli import main

    run = tmp_path / "broken.toml"
    run.write_text('[run]\nthreads = 1\n[collect]\npath = "../nowhere/activations.safetensors"'
                   '\n[sae]\npath = "../nowhere/sae"\n[probe]\npath = "../nowhere/probe.json"\n'
                   '[steer]\nbehavior = "velocity"\n[eval]\nmethods = ["fixed-scalar"]\n')
    assert main(["run", str(run), "--quick", "--out", str(tmp_path / "out"),
                 "--ray", cluster.address]) == 2
    err = capsys.readouterr().err
    assert "run 'broken': stage collect failed on " in err and "not found" in err
    assert ", node " in err and ", pid " in err
    log = tmp_path / "out" / "logs" / "collect.log"
    assert f"(log: {log})" in err and "not found" in log.read_text()
