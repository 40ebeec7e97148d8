"""The fine-tune and from-scratch ablations as runs: the run file's checks, a short
training run, and the trained policy evaluated as a method."""

import json

import pytest
import torch
from runfile_helpers import set_field, write_run

from clae_sdk.cli import main
from clae_sdk.errors import ClaeError
from clae_sdk.plugins import get_registry
from clae_sdk.policies.loading import load_policy_spec
from clae_sdk.runfile import load_run_config
from clae_sdk.runfile.stages import stage_plan
from clae_sdk.steering.method_specs import MethodSpec, build_method, spec_from_run


@pytest.fixture(scope="module")
def policy():
    return load_policy_spec("base")


FINE_TUNE = """\
[run]
name = "ft"

[steer]
behavior = "formation"
head = "gaussian"
num_envs = 2
num_steps = 10
episode_seconds = 0.1
total_steps = 480
num_minibatches = 4
update_epochs = 2
lr = 0.001

[eval]
methods = ["fine-tune"]
episodes = 2
batch = 2
episode_seconds = 0.2
"""


def test_a_fine_tune_run_trains_the_policy_and_evaluates_it(tmp_path, capsys, policy):
    path = tmp_path / "ft.toml"
    path.write_text(FINE_TUNE)
    out = tmp_path / "run"
    cfg = load_run_config(path, out=out)
    assert [s.name for s in stage_plan(cfg)] == ["steer", "eval:fine-tune"]  # no SAE
    assert main(["run", str(path), "--out", str(out)]) == 0, capsys.readouterr().err
    steer = out / "steer"
    record = json.loads((steer / "steer_config.json").read_text())
    assert (record["training"], record["policy"], record["obs_dim"]) == ("fine-tune", "base",
                                                                         65)
    rows = (steer / "scalars.csv").read_text().splitlines()
    assert len(rows) == 1 + 3  # 480 agent-steps / (10 x 16) per update
    trained = load_policy_spec(str(steer / "policy"))
    obs = torch.randn(32, 40)
    assert not torch.allclose(trained(obs), policy(obs))  # PPO moved the weights
    result = json.loads((out / "eval" / "fine-tune.json").read_text())
    assert result["method"] == "fine-tune"
    assert result["config"]["policy"] == str(steer / "policy")
    assert 0.0 <= result["collision_free_rate"] <= 1.0
    # the same run's policy through clae eval's --steer-run, and a wrong method for it
    assert spec_from_run(MethodSpec("fine-tune"), steer, "formation").policy == str(
        steer / "policy")
    with pytest.raises(ClaeError, match="'fine-tune' training.*use --method fine-tune"):
        spec_from_run(MethodSpec("scratch"), steer, "formation")
    with pytest.raises(ClaeError, match="use --method fine-tune"):
        spec_from_run(MethodSpec("clae"), steer, "formation")


def test_fine_tune_without_a_trained_policy_says_what_it_needs():
    formation = get_registry().get("behaviors", "formation")
    with pytest.raises(ClaeError, match="needs --steer-run DIR .* or --policy DIR"):
        build_method(MethodSpec("fine-tune"), formation)


@pytest.mark.parametrize("field, value, needles", [
    ("head", '"beta"', ["steer.head", "'beta'", "accepted: gaussian"]),
    ("action_repeat", "10", ["steer.action_repeat", "accepted: 1"]),
    ("fade_far", "0.5", ["steer.fade_far", "flies thrusts, not edits", "accepted: 0"]),
])
def test_fine_tune_settings_are_checked_before_any_work(tmp_path, capsys, field, value,
                                                        needles):
    path = tmp_path / "bad.toml"
    path.write_text(set_field(FINE_TUNE, "steer", field, value))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert all(n in err for n in needles), err
    assert not (tmp_path / "out").exists()


def test_a_run_trains_one_policy(tmp_path, capsys):
    path = write_run(tmp_path / "x.toml", methods='["clae", "fine-tune"]')
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "eval.methods" in err and "clae and fine-tune" in err and "separate" in err
