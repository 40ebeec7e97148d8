"""``steer.candidates``: a run trains one steering policy per seed and keeps the best."""

import json

import pytest
from runfile_helpers import set_field, write_run

from clae_sdk.cli import main
from clae_sdk.steering.candidates import SELECTION_FILE
from clae_sdk.steering.sweep import SR_TOLERANCE, SWEEP_SEED, choose

FILES = ["actor/config.json", "actor/actor.safetensors", "steer_config.json",
         "train_config.json", "scalars.csv", "checkpoint.pt"]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    root = tmp_path_factory.mktemp("candidates")
    text = set_field(write_run(root / "c.toml", methods='["clae"]').read_text(), "steer",
                     "candidates", "3")
    path = root / "c.toml"
    path.write_text(set_field(text, "steer", "select_episodes", "2"))
    assert main(["run", str(path), "--out", str(root / "run")]) == 0
    return path, root / "run"


def test_the_run_says_which_seed_it_kept(tmp_path, capsys):
    text = set_field(write_run(tmp_path / "c.toml", methods='["clae"]').read_text(), "steer",
                     "candidates", "2")
    (tmp_path / "c.toml").write_text(text)
    assert main(["run", str(tmp_path / "c.toml"), "--quick", "--out",
                 str(tmp_path / "run")]) == 0
    out = capsys.readouterr().out
    chosen = json.loads((tmp_path / "run" / "steer" / SELECTION_FILE).read_text())["chosen"]
    assert f"steer: kept seed {int(chosen)} of 0, 1 (velocity_error " in out


def test_each_seed_is_trained_and_the_chosen_one_is_the_run_s_policy(run):
    _, out = run
    steer = out / "steer"
    seeds = [json.loads((steer / "candidates" / f"seed_{s}" / "train_config.json")
                        .read_text())["seed"] for s in (0, 1, 2)]
    assert seeds == [0, 1, 2]
    actors = {s: (steer / "candidates" / f"seed_{s}" / "actor" / "actor.safetensors")
              .read_bytes() for s in (0, 1, 2)}
    assert len(set(actors.values())) == 3  # three different policies
    selection = json.loads((steer / SELECTION_FILE).read_text())
    chosen = int(selection["chosen"])
    assert selection["chosen_dir"] == f"candidates/seed_{chosen}"
    for name in FILES:
        assert (steer / name).read_bytes() == \
            (steer / "candidates" / f"seed_{chosen}" / name).read_bytes(), name
    assert selection["seed"] == SWEEP_SEED and selection["episodes"] == 2
    assert [row["seed"] for row in selection["rows"]] == [0.0, 1.0, 2.0]
    base = selection["base"]
    expected = choose(selection["rows"], "seed", selection["metric"],
                      base["collision_free_rate"], base_sr=base["success_rate"],
                      sr_tolerance=SR_TOLERANCE)
    assert (float(chosen), selection["feasible"]) == expected
    evaluated = json.loads((out / "eval" / "clae.json").read_text())
    assert evaluated["config"]["actor"] == str(steer / "actor")


def test_resume_keeps_the_trained_candidates(run, capsys):
    path, out = run
    steer = out / "steer"
    before = {s: (steer / "candidates" / f"seed_{s}" / "actor" / "config.json")
              .stat().st_mtime_ns for s in (0, 1, 2)}
    (steer / "actor" / "config.json").unlink()  # as if the run stopped while keeping one
    assert main(["run", str(path), "--out", str(out), "--resume"]) == 0
    after = {s: (steer / "candidates" / f"seed_{s}" / "actor" / "config.json")
             .stat().st_mtime_ns for s in (0, 1, 2)}
    assert after == before and (steer / "actor" / "config.json").is_file()
    assert "steer: done" in capsys.readouterr().out


def test_shipping_keeps_the_choice_and_leaves_the_candidates_behind(run, tmp_path):
    from clae_sdk.shipping import ship

    _, out = run
    shipped = ship("velocity", out.parent, [out.name], target=tmp_path / "velocity")
    steer = shipped / out.name / "steer"
    assert (steer / SELECTION_FILE).read_bytes() == (out / "steer" / SELECTION_FILE).read_bytes()
    assert (steer / "actor" / "actor.safetensors").read_bytes() == \
        (out / "steer" / "actor" / "actor.safetensors").read_bytes()
    assert not (steer / "candidates").exists() and not (steer / "checkpoint.pt").exists()
