"""``clae steer train``: a tiny PPO run end to end, resume, and one-line errors."""

import json

import pytest
from helpers import fused_sae

from clae_sdk.cli import main
from clae_sdk.probe import ProbeResult
from clae_sdk.sae import save_sae
from clae_sdk.steering import load_actor
from clae_sdk.steering.scalars import read_scalars

# 2 envs x 8 drones = 16 agents, 8-step rollouts: 128 agent-steps per update
TINY = ["--envs", "2", "--num-steps", "8", "--seconds", "0.05", "--ppo", "num_minibatches=4",
        "--ppo", "update_epochs=2"]


@pytest.fixture(scope="module")
def sae_dir(tmp_path_factory):
    return save_sae(fused_sae(), tmp_path_factory.mktemp("sae") / "sae")


def test_tiny_training_run_writes_its_outputs_and_resumes(sae_dir, tmp_path, capsys):
    out = tmp_path / "run"

    def train(steps, splice="error_preserving", *extra):
        return main(["steer", "train", "--sae", str(sae_dir), "--latents", "1,2,3", "--out",
                     str(out), "--splice", splice, "--steps", str(steps), *TINY, *extra])

    assert train(256) == 0
    assert "2 updates, 256 agent-steps" in capsys.readouterr().out
    for name in ("scalars.csv", "scalars.png", "checkpoint.pt", "train_config.json",
                 "actor/actor.safetensors", "actor/config.json", "steer_config.json"):
        assert (out / name).is_file(), name
    assert len(read_scalars(out / "scalars.csv")) == 2
    record = json.loads((out / "steer_config.json").read_text())
    assert record["splice"] == "error_preserving" and record["latents"] == [1, 2, 3]
    assert (record["behavior"], record["edit"], record["point"]) == ("velocity", "affine", "fused")
    actor = load_actor(out / "actor")
    assert actor.obs_dim == 9 + 3 + 6 and actor.head_name == "beta"
    assert train(384, "error_preserving", "--resume") == 0
    assert len(read_scalars(out / "scalars.csv")) == 3
    assert train(512, "reconstruction", "--resume") == 2
    err = capsys.readouterr().err
    assert "cannot resume with different steering settings" in err and "splice" in err


def test_latents_from_a_probe_file_and_another_head(sae_dir, tmp_path, capsys):
    probe = ProbeResult(selected=[5, 9], scores=[0.0] * 60, per_metric={}, k=2, n_splits=5)
    probe.save(tmp_path / "probe.json")
    out = tmp_path / "run"
    assert main(["steer", "train", "--sae", str(sae_dir), "--probe", str(tmp_path / "probe.json"),
                 "--out", str(out), "--head", "gaussian_tanh", "--steps", "128",
                 "--ppo", "target_kl=0.5", *TINY]) == 0
    assert json.loads((out / "steer_config.json").read_text())["latents"] == [5, 9]
    assert json.loads((out / "train_config.json").read_text())["target_kl"] == 0.5
    assert load_actor(out / "actor").obs_dim == 9 + 2 + 4


@pytest.mark.parametrize("extra, needles", [
    (["--behavior", "nope"], ["--behavior", "'nope'", "velocity"]),
    (["--edit", "nope"], ["--edit", "'nope'", "affine, multiplicative"]),
    (["--head", "nope"], ["--head", "beta, gaussian, gaussian_tanh"]),
    (["--splice", "nope"], ["--splice", "reconstruction, error_preserving"]),
    (["--scenario", "nope"], ["--scenario", "o_random"]),
    (["--latents", "1,999"], ["--latents", "999", "d_sae=60"]),
    (["--latents", "1,x"], ["--latents", "comma-separated"]),
    (["--latents", "1", "--probe", "p.json"], ["exactly one of --latents"]),
    (["--policy", "nope"], ["--policy", "base"]),
    (["--latents", "1", "--ppo", "head=beta"], ["--ppo", "--head"]),
])
def test_bad_arguments_are_one_line_with_exit_2(sae_dir, tmp_path, capsys, extra, needles):
    args = ["steer", "train", "--sae", str(sae_dir), "--out", str(tmp_path / "run"), *extra]
    if "--latents" not in extra and "--probe" not in extra:
        args += ["--latents", "1"]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0, err
    for needle in needles:
        assert needle in err, (needle, err)
    assert not (tmp_path / "run" / "scalars.csv").exists()


def _steer_dir(path, action_repeat, returns):
    from clae_sdk.steering.scalars import COLUMNS, write_scalars

    path.mkdir(parents=True)
    rows = [dict.fromkeys(COLUMNS, 0.0) | {"update": i, "global_step": 100 * (i + 1),
                                            "episodic_return": r}
            for i, r in enumerate(returns)]
    write_scalars(path / "scalars.csv", rows)
    (path / "steer_config.json").write_text(json.dumps({"action_repeat": action_repeat}))
    return path


def test_curves_draws_each_run_on_simulator_steps(tmp_path, capsys, monkeypatch):
    import clae_sdk.steering.scalars as scalars

    drawn = {}
    real_save = scalars.save_figure

    def keep(fig, path):
        drawn.update({line.get_label(): (list(line.get_xdata()), list(line.get_ydata()))
                      for line in fig.axes[0].lines})
        return real_save(fig, path)

    monkeypatch.setattr(scalars, "save_figure", keep)
    steering = _steer_dir(tmp_path / "clae" / "steer", 10, [-3.0, -2.0])
    tuned = _steer_dir(tmp_path / "tune" / "steer", 1, [-5.0, float("nan"), -4.0])
    out = tmp_path / "figs" / "curves.png"
    assert main(["steer", "curves", str(steering), f"fine-tune={tuned}", "--out", str(out)]) == 0
    assert out.read_bytes().startswith(b"\x89PNG") and str(out) in capsys.readouterr().out
    assert drawn["clae"] == ([1000, 2000], [-3.0, -2.0])  # 100 decisions x 10 steps each
    assert drawn["fine-tune"] == ([100, 300], [-5.0, -4.0])  # updates without a return left out
    assert main(["steer", "curves", str(tmp_path / "clae"), "--out", str(out)]) == 2
    assert "clae/scalars.csv not found" in capsys.readouterr().err
    assert main(["steer", "curves", str(steering), f"clae={tuned}", "--out", str(out)]) == 2
    assert "label 'clae' given twice" in capsys.readouterr().err
