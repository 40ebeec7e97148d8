"""Bad input: action shapes, non-finite actions, unknown scenarios, impossible densities."""

import pytest
import torch
from clae_scenarios import ORandom, SquareToSquare

from clae_sdk.sim.core import Simulator
from clae_sdk.sim.scenario import ScenarioError, get_scenario


def test_wrong_action_shape_names_the_expected_shape():
    sim = Simulator(2, 8, "o_random", noise=False)
    with pytest.raises(ValueError, match=r"\(2, 8, 4\)"):
        sim.step(torch.zeros(2, 4))


def test_nonfinite_actions_act_as_motor_off_and_are_counted():
    bad = Simulator(1, 8, "o_random", noise=True, seed=2)
    ref = Simulator(1, 8, "o_random", noise=True, seed=2)
    actions = torch.zeros(1, 8, 4)
    actions[0, 0, 1] = float("nan")
    actions[0, 3] = float("inf")
    actions[0, 5, 2] = float("-inf")
    cleaned = actions.clone()
    cleaned[~torch.isfinite(cleaned)] = -1.0
    for _ in range(100):
        obs, info = bad.step(actions)
        ref_obs, _ = ref.step(cleaned)
        assert torch.isfinite(obs).all()
        assert torch.equal(obs, ref_obs)
    assert info["nonfinite_actions"][0].tolist() == [1, 0, 0, 4, 0, 1, 0, 0]
    assert all(torch.isfinite(t).all() for t in bad.batch if isinstance(t, torch.Tensor))


def test_unknown_scenario_lists_accepted_names():
    with pytest.raises(ValueError, match="unknown scenario 'nowhere'.*o_random"):
        get_scenario("nowhere")
    with pytest.raises(ValueError, match="nowhere"):
        Simulator(1, 8, "nowhere")


def test_impossible_densities_are_rejected():
    with pytest.raises(ScenarioError, match=r"1\.5.*\[0, 1\]"):
        ORandom(density=1.5)
    with pytest.raises(ValueError, match=r"0\.9.*16 are needed.*\[0, 0\.75\]"):
        Simulator(1, 8, ORandom(density=0.9))
    with pytest.raises(ScenarioError, match="multiple of 4"):
        Simulator(1, 6, SquareToSquare())
