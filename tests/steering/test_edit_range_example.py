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
    # 2 episodes x 8 robots x 20 decisions (2 s at 10 Hz)
    assert out["decisions"] == 2 * 8 * 20
    assert bool((out["mean"] >= out["low"]).all() and (out["mean"] <= out["high"]).all())
    for share in (out["at_low"], out["at_high"]):
        assert bool(((share >= 0) & (share <= 1)).all())
    assert 0 < float(out["mean_abs"][k:].mean()) < 0.1  # the policy does offset the latents


def test_a_run_without_a_closed_loop_policy_is_refused(example, tmp_path) -> None:
    with pytest.raises(ClaeError, match="steer_config.json"):
        example["edit_range"]("velocity", tmp_path, 1, progress=False)
