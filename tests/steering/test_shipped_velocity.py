"""The shipped velocity artifacts load and steer (what ``clae eval`` and the demo use)."""

import pytest

from clae_sdk.runfile.load import read_toml
from clae_sdk.runfile.reproduce import RUNS_DIR
from clae_sdk.shipping import shipped_steer_run, with_shipped
from clae_sdk.steering.method_specs import MethodSpec, build_method, evaluate_spec, spec_from_run

SHORT = {"episodes": 2, "seed": 1_000_003, "batch": 2, "episode_seconds": 3.0,
         "progress": False}


@pytest.mark.parametrize("method", ["clae", "multiplicative"])
def test_a_shipped_steering_policy_edits_the_base_policy(method, velocity):
    spec = spec_from_run(MethodSpec(method), shipped_steer_run("velocity", method), "velocity")
    steer = read_toml(RUNS_DIR / "velocity" / f"{method}.toml")["steer"]
    assert spec.splice == "error_preserving" and spec.action_repeat == steer["action_repeat"]
    assert spec.sae.resolve().parent.name == "clae"  # the relative SAE path resolved
    steered = evaluate_spec(spec, velocity, **SHORT)
    base = evaluate_spec(MethodSpec("base"), velocity, **SHORT)
    assert steered["velocity_error"] != base["velocity_error"]
    assert steered["config"]["latents"] == build_method(spec, velocity)[1]["latents"]


def test_the_baselines_take_the_shipped_constants(velocity):
    fixed = with_shipped(MethodSpec("fixed-scalar"), "velocity")
    probe = with_shipped(MethodSpec("linear-probe"), "velocity")
    assert fixed.alpha is not None and fixed.latents and fixed.sae is not None
    assert probe.eta is not None and probe.linear_probe is not None
    build_method(probe, velocity)  # loads without fitting or sweeping
