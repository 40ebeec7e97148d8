"""The shipped formation and stealth artifacts steer, and their demo draws (what ``clae
eval`` and ``clae demo`` use without training)."""

import json

import pytest

from clae_sdk.cli import main
from clae_sdk.shipping import shipped_run, shipped_steer_run
from clae_sdk.steering.candidates import SELECTION_FILE
from clae_sdk.steering.evaluate import resolve_behavior
from clae_sdk.steering.fade import EditFade
from clae_sdk.steering.method_specs import MethodSpec, evaluate_spec, spec_from_run
from clae_sdk.steering.sweep import SR_TOLERANCE, SWEEP_SEED, choose

SHIPPED = [b for b in ("formation", "stealth") if shipped_run(b, "clae") is not None]
METRIC = {"formation": "formation_error", "stealth": "watchability"}
SHORT = {"episodes": 2, "seed": 1_000_003, "batch": 2, "episode_seconds": 3.0,
         "progress": False}


def test_the_formation_artifacts_ship():
    assert "formation" in SHIPPED


@pytest.mark.parametrize("method", ["clae", "multiplicative"])
@pytest.mark.parametrize("behavior", ["formation", "stealth"])
def test_the_shipped_policies_are_the_best_of_their_seeds(behavior, method):
    """Each keeps the best of two seeds: formation's CLAE one inside the base's CF / SR
    limits on the sweep worlds, the others the one nearest them (docs/results.md)."""
    steer = shipped_steer_run(behavior, method)
    selection = json.loads((steer / SELECTION_FILE).read_text())
    seeds = {"formation": 2, "stealth": 2}[behavior]
    assert [row["seed"] for row in selection["rows"]] == [float(s) for s in range(seeds)]
    assert (selection["seed"], selection["episodes"]) == (SWEEP_SEED, 200)
    base = selection["base"]
    assert (selection["chosen"], selection["feasible"]) == choose(
        selection["rows"], "seed", METRIC[behavior], base["collision_free_rate"],
        base_sr=base["success_rate"], sr_tolerance=SR_TOLERANCE)
    if (behavior, method) == ("formation", "clae"):  # a seed inside the limits was found
        assert selection["feasible"]
    latents = json.loads((steer / "steer_config.json").read_text())["latents"]
    assert latents == json.loads(shipped_run(behavior, "clae").probe.read_text())["selected"]
    assert len(latents) == {"formation": 32, "stealth": 16}[behavior]  # docs/results.md


@pytest.mark.parametrize("behavior", SHIPPED)
def test_a_shipped_steering_policy_edits_the_base_policy(behavior):
    spec = spec_from_run(MethodSpec("clae"), shipped_steer_run(behavior, "clae"), behavior)
    assert spec.splice == "error_preserving" and spec.action_repeat == 10
    # both fade their edits out near cylinders (docs/results.md, Tables (b) and (c))
    assert spec.fade == EditFade(0.2, 0.5)
    item = resolve_behavior(behavior)
    steered = evaluate_spec(spec, item, **SHORT)
    base = evaluate_spec(MethodSpec("base"), item, **SHORT)
    assert steered["scenario"] == item.scenario
    assert steered[METRIC[behavior]] != base[METRIC[behavior]]


@pytest.mark.parametrize("behavior", SHIPPED)
def test_the_demo_draws_every_scenario(behavior, tmp_path):
    out = tmp_path / behavior
    assert main(["demo", behavior, "--out", str(out), "--episodes", "1", "--seconds", "2"]) == 0
    metrics = json.loads((out / "metrics.json").read_text())
    if behavior == "formation":  # both scenarios, a picture each
        assert set(metrics) == {"square_to_square", "random_to_square"}
        pictures = ["top_down_square_to_square.png", "top_down_random_to_square.png"]
    else:
        assert set(metrics) == {"base", "clae"}
        pictures = ["top_down.png"]
    for name in pictures:
        assert (out / name).stat().st_size > 1000
    assert not (out / "velocity_traces.png").exists()


def test_a_behavior_without_shipped_artifacts_has_no_demo(capsys):
    assert main(["demo", "altitude_band"]) == 2
    assert "no shipped CLAE artifacts for 'altitude_band'" in capsys.readouterr().err
