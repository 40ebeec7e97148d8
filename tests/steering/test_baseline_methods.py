"""The linear-probe method and the alpha / eta sweeps."""

import pytest
import torch
from helpers import fused_sae

from clae_sdk.collect import CollectConfig, collect_activations
from clae_sdk.errors import ClaeError
from clae_sdk.intervention import InterventionPoint
from clae_sdk.linear_probe import ProbeTarget, fit_dataset_probe
from clae_sdk.sim.core import Simulator
from clae_sdk.steering.evaluate import evaluate_method
from clae_sdk.steering.methods import BaseMethod, LinearProbeMethod, fixed_scalar_method
from clae_sdk.steering.sweep import choose, sweep_alpha, sweep_eta

POINT = InterventionPoint("fused")
TINY = {"episodes": 2, "batch": 2, "episode_seconds": 1.0, "progress": False}


@pytest.fixture(scope="module")
def probe():
    data = collect_activations(CollectConfig(steps=60, envs=2, seed=0), progress=False)
    return fit_dataset_probe(data)


def test_linear_probe_method_edits_towards_the_reference(policy, velocity, probe):
    sim = Simulator(2, 8, "o_random", noise=False, seed=0)
    context = velocity.reset(sim.state, sim.world)
    method = LinearProbeMethod(policy, POINT, probe, eta=0.05)
    method.start(sim, velocity, context)
    ref = context.reference_velocity(sim.state)
    with torch.no_grad():
        expected = POINT.run(policy, lambda x: x + probe.perturbation(x, ref, 0.05), sim.obs)
        assert torch.equal(method.actions(sim.obs, sim.state, context), expected)
        assert not torch.equal(expected, policy(sim.obs))
    assert method.config()["eta"] == 0.05 and method.config()["target"] == "reference_velocity"


def test_linear_probe_with_eta_zero_is_the_base(policy, velocity, probe):
    base = evaluate_method(BaseMethod(policy), velocity, **TINY)
    assert evaluate_method(LinearProbeMethod(policy, POINT, probe, eta=0.0), velocity,
                           **TINY) == base


def test_a_target_the_behavior_does_not_record_is_an_error(policy, velocity, probe):
    from dataclasses import replace

    bad = replace(probe, target=ProbeTarget("velocity", "nope"))
    with pytest.raises(ClaeError, match="no record column 'nope'.*reference_velocity"):
        evaluate_method(LinearProbeMethod(policy, POINT, bad), velocity, **TINY)


def test_choose_best_metric_within_one_point_of_base_cf():
    rows = [{"alpha": 0.0, "collision_free_rate": 0.90, "err": 0.8},
            {"alpha": 0.5, "collision_free_rate": 0.895, "err": 0.6},
            {"alpha": -1.0, "collision_free_rate": 0.85, "err": 0.1},  # too many crashes
            {"alpha": -0.25, "collision_free_rate": 0.95, "err": 0.6}]  # tie: smaller |alpha|
    assert choose(rows, "alpha", "err", base_cf=0.90) == (-0.25, True)
    assert choose(rows[:3], "alpha", "err", base_cf=0.90) == (0.5, True)
    assert choose(rows[:3], "alpha", "err", base_cf=0.90, maximize=True) == (0.0, True)
    assert choose(rows[2:3], "alpha", "err", base_cf=0.90) == (-1.0, False)


def test_choose_with_a_success_rate_limit_and_the_closest_when_none_is_within():
    rows = [{"seed": 0.0, "collision_free_rate": 0.99, "success_rate": 0.93, "err": 0.1},
            {"seed": 1.0, "collision_free_rate": 0.985, "success_rate": 0.975, "err": 0.2},
            {"seed": 2.0, "collision_free_rate": 0.97, "success_rate": 0.98, "err": 0.05}]
    limits = {"base_cf": 0.99, "base_sr": 0.985, "sr_tolerance": 0.02}
    assert choose(rows, "seed", "err", base_cf=0.99) == (0.0, True)  # CF alone: seed 0
    assert choose(rows, "seed", "err", **limits) == (1.0, True)  # seed 0 arrives too rarely
    # none within both: seed 0 is 0.025 short of SR, seed 2 0.01 short of CF
    assert choose([rows[0], rows[2]], "seed", "err", **limits) == (2.0, False)


def test_sweeps_record_every_value_and_the_choice(policy, velocity, probe):
    sae = fused_sae(steps=50)
    result = sweep_alpha(lambda a: fixed_scalar_method(policy, POINT, sae, 3, a), velocity,
                         BaseMethod(policy), alphas=(0.0, 2.0), **TINY)
    assert result.parameter == "alpha" and result.metric == "velocity_error"
    assert [r["alpha"] for r in result.rows] == [0.0, 2.0]
    assert result.rows[0] == {"alpha": 0.0, **result.base}  # alpha 0 is the base
    assert result.chosen in (0.0, 2.0) and result.feasible
    assert result.as_dict()["episodes"] == 2
    etas = sweep_eta(lambda e: LinearProbeMethod(policy, POINT, probe, e), velocity,
                     BaseMethod(policy), etas=(0.0, 0.1), metric="velocity_error_z", **TINY)
    assert etas.metric == "velocity_error_z" and len(etas.rows) == 2
    with pytest.raises(ClaeError, match="unknown behavior metric 'nope'"):
        sweep_eta(lambda e: LinearProbeMethod(policy, POINT, probe, e), velocity,
                  BaseMethod(policy), etas=(0.0,), metric="nope", **TINY)
