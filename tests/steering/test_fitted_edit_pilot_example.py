"""examples/fitted_edit_pilot.py: the shipped edit box fitted to the teacher every decision."""

import runpy
from pathlib import Path

import pytest

from clae_sdk.errors import ClaeError

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "fitted_edit_pilot.py"


def test_edits_fitted_to_the_teacher_track_far_closer_than_the_base() -> None:
    """On the same 2 episodes (3 s each) the held edits fitted to the expert pilot's
    ``v* + (v* - v)`` thrusts have well under the base's velocity error and fit closely."""
    compare = runpy.run_path(str(EXAMPLE))["compare"]
    results = compare(2, iters=15, batch=2, episode_seconds=3.0, progress=False)
    base, fitted = results["base"], results["fitted-edit"]
    assert 0 < fitted["velocity_error"] < 0.6 * base["velocity_error"]  # measured 0.37 -> 0.12
    assert fitted["collision_free_rate"] >= base["collision_free_rate"]
    assert fitted["fit_error"] < 0.05  # squared thrust distance, 4 motors in [-1, 1]


def test_edits_fitted_to_the_formation_teacher_hold_the_squares_closer() -> None:
    """The same for the formation behavior: on 2 episodes (6 s each) the fitted edits have
    a lower formation error than the base policy, at its collision-free rate."""
    compare = runpy.run_path(str(EXAMPLE))["compare"]
    results = compare(2, iters=15, batch=2, episode_seconds=6.0, progress=False,
                      behavior="formation")
    base, fitted = results["base"], results["fitted-edit"]
    assert 0 < fitted["formation_error"] < 0.8 * base["formation_error"]  # 0.150 -> 0.095
    assert fitted["collision_free_rate"] >= base["collision_free_rate"]


def test_edits_fitted_to_the_stealth_teacher_are_seen_far_less() -> None:
    """The same for the stealth behavior: on 2 episodes (6 s each) the fitted edits, flying
    the expert's way round the zones, are seen far less than the base policy."""
    compare = runpy.run_path(str(EXAMPLE))["compare"]
    results = compare(2, iters=15, batch=2, episode_seconds=6.0, progress=False,
                      behavior="stealth")
    base, fitted = results["base"], results["fitted-edit"]
    assert fitted["watchability"] < 0.5 * base["watchability"]  # measured 4,249 -> 994
    assert fitted["collision_free_rate"] >= base["collision_free_rate"]


def test_a_gain_for_a_teacher_without_one_is_refused_by_name() -> None:
    compare = runpy.run_path(str(EXAMPLE))["compare"]
    with pytest.raises(ClaeError, match="teacher_gain; behavior 'stealth' has none"):
        compare(1, gain=1.0, behavior="stealth", progress=False)
