"""examples/velocity_reference_pilot.py: a custom steering method through evaluate_method."""

import runpy
from pathlib import Path

import pytest

from clae_sdk.errors import ClaeError
from clae_sdk.sim.core import Simulator

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "velocity_reference_pilot.py"


@pytest.fixture(scope="module")
def example() -> dict:
    return runpy.run_path(str(EXAMPLE))


def test_the_controller_handed_v_star_tracks_it_far_closer_than_the_base(example) -> None:
    """On the same 4 episodes (5 s each) the pilot flying v* has under half the base's
    velocity error, on every axis, and crashes no more."""
    results = example["compare"](4, batch=4, episode_seconds=5.0, progress=False)
    base, pilot = results["base"], results["reference-pilot"]
    for column in ("velocity_error", "velocity_error_x", "velocity_error_y",
                   "velocity_error_z"):
        assert 0 < pilot[column] < 0.5 * base[column], column
    assert pilot["collision_free_rate"] >= base["collision_free_rate"]


def test_a_preview_of_the_planned_acceleration_tracks_closer_still(example) -> None:
    """Commanded ``v* + a_ref / 4`` (the feed-forward that cancels the proportional loop's
    lag) the pilot's velocity error falls well below that of the pilot handed ``v*``."""
    settings = {"batch": 4, "episode_seconds": 5.0, "progress": False}
    plain = example["compare"](4, **settings)["reference-pilot"]
    ahead = example["compare"](4, feed_forward=0.25, **settings)["reference-pilot"]
    assert ahead["velocity_error"] < 0.8 * plain["velocity_error"]


def test_more_feedback_without_a_preview_tracks_closer_too(example) -> None:
    """Commanded ``v* + K (v* - v)`` (its velocity loop's gain doubled, still no preview)
    the pilot tracks well below the pilot handed ``v*``, and crashes no more."""
    settings = {"batch": 4, "episode_seconds": 5.0, "progress": False}
    plain = example["compare"](4, **settings)["reference-pilot"]
    stiffer = example["compare"](4, gain=1.0, **settings)["reference-pilot"]
    assert stiffer["velocity_error"] < 0.8 * plain["velocity_error"]
    assert stiffer["collision_free_rate"] >= plain["collision_free_rate"]


def test_a_behavior_without_a_reference_velocity_is_refused(example) -> None:
    from clae_sdk.plugins import get_registry

    formation = get_registry().get("behaviors", "formation")
    sim = Simulator(1, 8, formation.scenario, noise=False, seed=0)
    with pytest.raises(ClaeError, match="behavior 'formation' has none"):
        example["ReferencePilot"]().start(sim, formation, None)
