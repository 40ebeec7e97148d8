"""A run file with a warm start: ``clae run`` warm-starts the steering policy, then PPO."""

import json
from pathlib import Path

import pytest

from clae_sdk.cli import main
from clae_sdk.runfile import load_run_config
from clae_sdk.steering.scalars import read_scalars
from clae_sdk.steering.warm_start import WARM_START_FILE

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "runs" / "velocity_warm_start.toml"


@pytest.mark.parametrize(("behavior", "clearance"), [("velocity", 0.0), ("formation", 10.0)])
def test_the_example_run_files_reuse_the_shipped_sae_and_warm_start(behavior, clearance):
    cfg = load_run_config(ROOT / "examples" / "runs" / f"{behavior}_warm_start.toml")
    assert (cfg.steer.warm_start_episodes, cfg.steer.warm_start_window) == (4, 5)
    assert cfg.steer.behavior == behavior and cfg.steer.warm_start_clearance == clearance
    run_dir = ROOT / "runs" / f"{behavior}_warm_start"  # the default out: paths start there
    shipped = ROOT / "clae_sdk" / "artifacts" / behavior / "clae"
    assert (run_dir / cfg.sae.path).resolve() == shipped / "sae"
    assert (run_dir / cfg.probe.path).resolve() == shipped / "probe.json"
    assert (shipped / "probe.json").is_file()


def test_a_quick_warm_started_run_writes_the_warm_start_rows_then_trains(tmp_path, capsys):
    shipped = ROOT / "clae_sdk" / "artifacts" / "velocity" / "clae"
    text = EXAMPLE.read_text().replace("../../clae_sdk/artifacts/velocity/clae", str(shipped))
    path = tmp_path / "warm.toml"
    path.write_text(text)
    out = tmp_path / "run"
    assert main(["run", str(path), "--quick", "--out", str(out)]) == 0, capsys.readouterr().err
    rows = read_scalars(out / "steer" / WARM_START_FILE)
    # --quick: one 1 s episode of 2 envs = 10 decisions, two 5-step windows
    assert [row["window"] for row in rows] == [0, 1] and rows[-1]["episodes"] == 1
    assert all(row["grad_norm"] > 0 for row in rows)
    config = json.loads((out / "steer" / "train_config.json").read_text())
    assert config["warm_start_episodes"] == 1
    assert (out / "steer" / "actor" / "actor.safetensors").is_file()
    assert (out / "eval" / "clae.json").is_file()
