"""An ``eval:<method>`` stage of ``clae run --ray`` whose episodes span four simulator
batches runs as block tasks on both nodes of the cluster and writes the JSON that one
process writes, to the last digit; ``--resume`` then skips the finished evaluations."""

from __future__ import annotations

import json

import pytest
from ray_helpers import log_headers

pytest.importorskip("ray")

METHODS = ["base", "sae", "clae", "fixed-scalar", "linear-probe"]
EPISODES, BATCH = 8, 2  # four batches of 0.5 s episodes: two blocks of two batches


def _run_file(tmp_path, baseline):
    clae = baseline / "clae"
    run = tmp_path / "evals.toml"
    run.write_text(f'[run]\nname = "evals"\nthreads = 1\n'
                   f'[collect]\npath = "{clae / "activations.safetensors"}"\n'
                   f'[sae]\npath = "{clae / "sae"}"\n[probe]\npath = "{clae / "probe.json"}"\n'
                   f'[steer]\nbehavior = "velocity"\npath = "{clae / "steer"}"\n'
                   f'[eval]\nmethods = {json.dumps(METHODS)}\nepisodes = {EPISODES}\n'
                   f'batch = {BATCH}\nepisode_seconds = 0.5\nsweep_episodes = 2\n'
                   f'probe_target = "velocity:reference_velocity"\n')
    return run


def _evals(out):
    """Every eval JSON of a run directory, its own path written as RUN."""
    return {p.name: p.read_text().replace(str(out), "RUN")
            for p in sorted((out / "eval").glob("*.json"))}


def test_an_eval_of_four_batches_runs_as_blocks_on_both_nodes(cluster, baseline, tmp_path):
    from clae_sdk.cli import main

    run = _run_file(tmp_path, baseline)
    one, ray = tmp_path / "one", tmp_path / "ray"
    assert main(["run", str(run), "--out", str(one)]) == 0  # in this process, no Ray
    assert main(["run", str(run), "--out", str(ray), "--ray", cluster.address,
                 "--jobs", "1"]) == 0
    assert len(_evals(one)) == len(METHODS)
    assert _evals(ray) == _evals(one)  # every digit, the sweeps and configs too
    for method in METHODS:
        lines = (ray / "logs" / f"eval_{method}.log").read_text().splitlines()
        blocks = [line for line in lines if line.startswith("evals: block ")
                  or line.startswith("block ")]
        assert [b.split(":")[0].removeprefix("evals: ") for b in blocks] == [
            "block 1/2", "block 2/2"], (method, lines)
        nodes = {b.split(", node ")[1].split(",")[0] for b in blocks}
        assert len(nodes) == 2 and "-" not in nodes, (method, blocks)
    stage_nodes = {line.split(", node ")[1].split(",")[0] for line in log_headers(ray)}
    assert "-" not in stage_nodes
    # a resume treats the finished evaluations as finished
    assert main(["run", str(run), "--out", str(ray), "--ray", cluster.address,
                 "--resume"]) == 0
    again = json.loads((ray / "stages.json").read_text())["invocations"][-1]["stages"]
    assert {k: v["status"] for k, v in again.items() if k.startswith("eval:")} == {
        f"eval:{m}": "skipped" for m in METHODS}
    assert _evals(ray) == _evals(one)
