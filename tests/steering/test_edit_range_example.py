"""examples/edit_range.py: how the shipped velocity policy's edits use the edit box."""

import runpy
from pathlib import Path

import pytest

from clae_sdk.errors import ClaeError

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "edit_range.py"
SHIPPED = ROOT / "clae_sdk" / "artifacts" / "velocity"


@pytest.fixture(scope="module")
def example() -> dict:
    return runpy.run_path(str(EXAMPLE))


def test_every_decision_is_recorded_and_inside_the_box(example) -> None:
    out = example["edit_range"]("velocity", SHIPPED / "clae" / "steer", 2, batch=2,
                                episode_seconds=2.0, progress=False)
    k = len(out["latents"])
    assert out["latents"][:2] == [52, 39] and out["mean"].shape == (2 * k,)
    # 2 episodes x 8 robots x 40 decisions (2 s at 20 Hz, the shipped policy's rate)
    assert out["decisions"] == 2 * 8 * 40
    assert bool((out["mean"] >= out["low"]).all() and (out["mean"] <= out["high"]).all())
    for share in (out["at_low"], out["at_high"]):
        assert bool(((share >= 0) & (share <= 1)).all())
    assert 0 < float(out["mean_abs"][k:].mean()) < 0.1  # the policy does offset the latents


def test_a_run_without_a_closed_loop_policy_is_refused(example, tmp_path) -> None:
    with pytest.raises(ClaeError, match="steer_config.json"):
        example["edit_range"]("velocity", tmp_path, 1, progress=False)


def test_edits_scaled_to_zero_fly_the_base_policy_and_doubled_ones_move_further(example
                                                                              ) -> None:
    from clae_sdk.policies.loading import load_policy_spec
    from clae_sdk.steering.evaluate import evaluate_method, resolve_behavior
    from clae_sdk.steering.methods import BaseMethod

    settings = {"batch": 2, "episode_seconds": 2.0, "progress": False}
    run = SHIPPED / "clae" / "steer"
    base = evaluate_method(BaseMethod(load_policy_spec("base", "cpu")),
                           resolve_behavior("velocity"), 2, **settings)
    unedited = example["edit_range"]("velocity", run, 2, scale=0.0, **settings)
    assert unedited["metrics"] == base  # the error-preserving splice of the identity edit
    k = len(unedited["latents"])
    assert float(unedited["mean_abs"][k:].max()) == 0.0
    plain = example["edit_range"]("velocity", run, 2, **settings)
    doubled = example["edit_range"]("velocity", run, 2, scale=2.0, **settings)
    assert float(doubled["mean_abs"][k:].mean()) > 1.2 * float(plain["mean_abs"][k:].mean())
    assert float(doubled["at_high"][k:].mean()) > float(plain["at_high"][k:].mean())
    assert doubled["metrics"]["velocity_error"] != plain["metrics"]["velocity_error"]
