"""``clae reproduce velocity --quick``: every shipped run, shared artifacts, Table (a)."""

import json

from clae_sdk.cli import main
from clae_sdk.runfile.reproduce import load_runs, shipped_behaviors, shipped_runs
from clae_sdk.steering.method_specs import METHODS

ROWS = ["base", "fixed-scalar", "linear-probe", "multiplicative", "clae"]


def test_the_shipped_velocity_runs_load_and_cover_every_method(tmp_path):
    assert "velocity" in shipped_behaviors()
    assert [p.stem for p in shipped_runs("velocity")][0] == "clae"
    configs = load_runs("velocity", tmp_path)
    assert sorted(m for c in configs for m in c.eval.methods) == sorted(METHODS)
    first = configs[0]
    assert (first.sae.d_sae, first.probe.k, first.steer.total_steps) == (120, 4, 5_000_000)
    assert first.collect.steps * first.collect.envs * first.collect.drones == 192_000
    for cfg in configs[1:]:  # everything after the first reuses its data, SAE and probe
        assert cfg.sae.path == "../clae/sae" and cfg.probe.path == "../clae/probe.json"
    assert not any(tmp_path.iterdir())


def test_reproduce_quick_runs_everything_and_prints_table_a(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("COLUMNS", "200")  # rich: room for the full method names
    out = tmp_path / "rep"
    assert main(["reproduce", "velocity", "--quick", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Table (a): velocity" in text
    table_lines = [line for line in text.splitlines() if line.startswith("│")]
    assert [line.split("│")[1].strip() for line in table_lines] == ROWS
    table = json.loads((out / "table_a.json").read_text())
    assert [r["method"] for r in table["rows"]] == ROWS
    assert len((out / "table_a.md").read_text().splitlines()) == 2 + len(ROWS)
    assert not (out / "multiplicative" / "sae").exists()  # shared, not made again
    stages = json.loads((out / "base" / "stages.json").read_text())["invocations"][0]["stages"]
    assert stages["sae"] == {"status": "reused", "seconds": stages["sae"]["seconds"],
                             "output": str(out / "clae" / "sae")}
    fixed = json.loads((out / "fixed_scalar" / "eval" / "fixed-scalar.json").read_text())
    assert fixed["config"]["sweep"]["episodes"] == 1  # alpha swept on the quick budget


def test_reproduce_names_the_behaviors_it_has(capsys):
    assert main(["reproduce", "nope", "--quick"]) == 2
    err = capsys.readouterr().err
    assert "no shipped runs for 'nope'" in err and "velocity" in err
