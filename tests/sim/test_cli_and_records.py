"""``clae sim run``, rollout records, pictures and the reward."""

import numpy as np
import torch
from sim_helpers import Fixed
from typer.testing import CliRunner

from clae_sdk.cli import main
from clae_sdk.cli.sim import app
from clae_sdk.sim.core import Simulator
from clae_sdk.sim.render import render_png
from clae_sdk.sim.reward import quadswarm_reward
from clae_sdk.sim.rollout import load_record, rollout
from clae_sdk.sim.simple_policies import hover_policy, make_simple_policy


def test_sim_run_writes_npz_and_png(tmp_path):
    result = CliRunner().invoke(app, ["run", "--scenario", "cameras", "--policy", "random",
                                      "--seconds", "0.5", "--out", str(tmp_path), "--gif"])
    assert result.exit_code == 0, result.output
    record = load_record(tmp_path / "episode_000.npz")
    assert record["positions"].shape == (51, 1, 8, 3) and record["actions"].shape == (50, 1, 8, 4)
    assert str(record["scenario"]) == "cameras" and record["cameras"].shape == (1, 3, 4)
    for suffix in (".png", ".gif"):
        assert (tmp_path / f"episode_000{suffix}").stat().st_size > 1000


def test_sim_run_rejects_unknown_names(tmp_path, capsys):
    assert main(["sim", "run", "--policy", "ppo", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--policy 'ppo'" in err and "expert, hover, random" in err
    assert main(["sim", "run", "--scenario", "mars", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "--scenario" in err and "o_random" in err and err.strip().count("\n") == 0


def test_hover_rollout_record(tmp_path):
    sim = Simulator(2, 3, Fixed([[0, 0, 2], [1, 1, 2], [2, 0, 2]]), noise=False)
    record = rollout(sim, hover_policy(), steps=100)
    assert np.abs(record["positions"][-1] - record["positions"][0]).max() < 1e-3
    assert record["success"].all() and record["collision_free"].all()
    assert render_png(record, tmp_path / "hover.png", env=1).stat().st_size > 1000


def test_random_policy_is_seeded():
    obs = torch.zeros(2, 8, 40)
    a, b = make_simple_policy("random", 3)(obs), make_simple_policy("random", 3)(obs)
    assert torch.equal(a, b) and a.abs().max() <= 1


def test_reward_terms():
    sim = Simulator(1, 2, Fixed([[0, 0, 2], [0.1, 0, 2]], goals=[[1, 0, 2], [0.1, 0, 2]]),
                    noise=False)
    r = quadswarm_reward(sim.state, torch.zeros(1, 2, 4), sim.params.arm)[0]
    # drone 0: -0.005 (1 m + upright -1) - proximity 0.01 (4 - 4 * 0.1 / 0.184)
    proximity = 0.01 * (4 - 4 * 0.1 / (4 * sim.params.arm))
    assert torch.allclose(r, torch.tensor([-proximity, 0.005 - proximity]), atol=1e-6)
