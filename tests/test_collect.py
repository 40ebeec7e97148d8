"""Activation collection: shapes, trajectory ids, columns against a plain rollout, errors."""

import pytest
import torch

from clae_sdk.behavior import behavior_generator, reset_behavior
from clae_sdk.cli import main
from clae_sdk.collect import CollectConfig, collect_activations
from clae_sdk.dataset import ActivationDataset
from clae_sdk.errors import ClaeError
from clae_sdk.intervention import InterventionPoint
from clae_sdk.plugins import get_registry
from clae_sdk.policies.loading import load_policy_spec
from clae_sdk.sim.core import Simulator

ENVS, DRONES = 2, 8
# 5-step episodes: 12 steps span episodes 0, 1 and the start of 2
TINY = CollectConfig(steps=12, envs=ENVS, drones=DRONES, seed=7, episode_seconds=0.05,
                     behavior="velocity")


@pytest.fixture(scope="module")
def dataset():
    return collect_activations(TINY, progress=False)


def test_shapes_columns_and_metadata(dataset):
    rows = TINY.steps * ENVS * DRONES
    assert dataset.activations.shape == (rows, 30)
    assert dataset.activations.dtype == torch.float32
    for name, shape in {"velocity": (rows, 3), "position": (rows, 3), "goal": (rows, 3),
                        "reference_velocity": (rows, 3), "speed": (rows,), "time": (rows,),
                        "collided": (rows,)}.items():
        assert dataset.columns[name].shape == shape, name
    assert torch.allclose(dataset.columns["speed"], dataset.columns["velocity"].norm(dim=-1))
    meta = dataset.metadata
    assert (meta["policy"], meta["point"], meta["scenario"], meta["seed"], meta["steps"]) == \
        ("base", "fused", "o_random", 7, 12)
    assert meta["episodes"] == 3


def test_traj_ids_are_one_per_robot_and_episode(dataset):
    ids = dataset.traj_id.reshape(TINY.steps, ENVS * DRONES)
    episode = torch.tensor([0] * 5 + [1] * 5 + [2] * 2)
    expected = episode[:, None] * ENVS * DRONES + torch.arange(ENVS * DRONES)
    assert torch.equal(ids, expected)
    assert dataset.traj_id.unique().numel() == 3 * ENVS * DRONES
    time = dataset.columns["time"].reshape(TINY.steps, -1)
    assert torch.allclose(time[:, 0], 0.01 * torch.tensor([0, 1, 2, 3, 4] * 2 + [0, 1.0]))


def test_columns_and_activations_match_a_plain_rollout():
    cfg = CollectConfig(steps=9, envs=ENVS, drones=DRONES, seed=3, every=2,
                        episode_seconds=0.04, behavior="velocity")
    data = collect_activations(cfg, progress=False)
    policy = load_policy_spec("base")
    point = InterventionPoint("fused")
    behavior = get_registry().get("behaviors", "velocity")
    sim = Simulator(ENVS, DRONES, "o_random", noise=True, seed=3, episode_seconds=0.04)
    gen = behavior_generator(3)
    ctx = reset_behavior(behavior, sim.state, sim.world, gen)
    kept = {"activations": [], "velocity": [], "position": [], "goal": [],
            "reference_velocity": [], "collided": []}
    with torch.no_grad():
        for step in range(cfg.steps):
            s = sim.state
            if step % 2 == 0:
                kept["activations"].append(point.read(policy, sim.obs).reshape(-1, 30))
                kept["velocity"].append(s.vel.reshape(-1, 3).clone())
                kept["position"].append(s.pos.reshape(-1, 3).clone())
                kept["goal"].append(s.goals.reshape(-1, 3).clone())
                kept["collided"].append(s.collided.reshape(-1).clone())
                kept["reference_velocity"].append(
                    behavior.reference_velocity(s, ctx).reshape(-1, 3).clone())
            _, info = sim.step(policy(sim.obs))
            if bool(info["done"].all()):
                sim.reset()
                ctx = reset_behavior(behavior, sim.state, sim.world, gen)
    assert data.activations.shape[0] == 5 * ENVS * DRONES
    assert torch.equal(data.activations, torch.cat(kept.pop("activations")))
    for name, parts in kept.items():
        assert torch.equal(data.columns[name], torch.cat(parts)), name


def test_saved_file_round_trips_through_the_cli(tmp_path, capsys):
    out = tmp_path / "acts.safetensors"
    assert main(["collect", "--out", str(out), "--steps", "4", "--envs", "2", "--every", "2",
                 "--seed", "1", "--no-noise"]) == 0
    assert "32 rows of 30-d 'fused' activations" in capsys.readouterr().out
    data = ActivationDataset.load(out)
    assert data.activations.shape == (32, 30)
    assert data.metadata["noise"] is False and data.metadata["point"] == "fused"
    assert "reference_velocity" not in data.columns and "velocity" in data.columns


@pytest.mark.parametrize("option, value, listed", [
    ("--policy", "nope", "base"),
    ("--scenario", "nope", "o_random"),
    ("--behavior", "nope", "velocity"),
])
def test_unknown_names_are_one_line_errors(tmp_path, capsys, option, value, listed):
    args = ["collect", "--out", str(tmp_path / "a.safetensors"), "--steps", "2", "--envs", "1",
            option, value]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and option in err and repr(value) in err and listed in err
    assert not (tmp_path / "a.safetensors").exists()


def test_library_errors_name_what_is_available():
    with pytest.raises(ClaeError, match="unknown behavior 'nope'; available: .*velocity"):
        collect_activations(CollectConfig(steps=1, envs=1, behavior="nope"), progress=False)
    with pytest.raises(ClaeError, match="unknown scenario 'nope'; available: .*o_random"):
        collect_activations(CollectConfig(steps=1, envs=1, scenario="nope"), progress=False)
    with pytest.raises(ClaeError, match="'hover' has no intervention point.*with one: base"):
        collect_activations(CollectConfig(steps=1, envs=1, policy="hover"), progress=False)
