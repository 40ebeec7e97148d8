"""The stealth reward terms, probe metrics and camera grid, by hand."""

from types import SimpleNamespace

import pytest
import torch
from clae_stealth.cameras import zone_grid
from clae_stealth.probes import PROBES, probe_metrics
from clae_stealth.terms import MarginPenalty, ZonePenalty

from clae_sdk.sim.cameras import zone_distance

# one camera at the origin looking along +x, radius 2.5 m
CAMERA = torch.tensor([[[0.0, 0.0, 1.0, 0.0]]])


def _state(*xy):
    pos = torch.tensor([[[x, y, 1.0] for x, y in xy]])
    return SimpleNamespace(pos=pos, cameras=CAMERA, camera_radius=2.5)


def test_the_zone_term_charges_one_per_camera_a_robot_is_exposed_to():
    reward = ZonePenalty().compute(_state((1.0, 0.0), (-1.0, 0.0)), None)
    assert reward.tolist() == [[-1.0, 0.0]]


def test_the_margin_term_is_minus_the_penalty_near_a_zone():
    # 0.25 m outside the zone (x = -0.25 behind the camera): (1 - 0.25 / 0.5) ** 2 = 0.25
    reward = MarginPenalty(margin=0.5, exponent=2.0).compute(_state((-0.25, 0.0), (-3.0, 0)),
                                                             None)
    assert reward[0].tolist() == pytest.approx([-0.25, 0.0])


def test_the_grid_points_are_x_outer_y_inner_at_minus_zero_plus_step():
    pos = torch.tensor([[[-1.0, 0.3, 1.0]]], dtype=torch.float64)  # behind the camera
    grid = zone_grid(pos, CAMERA.double(), 2.5, step=0.1)
    assert grid.dtype == torch.float64
    offsets = torch.tensor([-0.1, 0.0, 0.1], dtype=torch.float64)
    points = torch.stack([torch.stack([pos[0, 0, 0] + dx, pos[0, 0, 1] + dy])
                          for dx in offsets for dy in offsets])[None, None]
    expected = zone_distance(points, CAMERA.double(), 2.5).amin(-1)
    assert torch.equal(grid, expected)
    # behind the camera the distance is -x: 1.1, 1.1, 1.1, 1.0, ..., 0.9
    assert grid[0, 0].tolist() == pytest.approx([1.1] * 3 + [1.0] * 3 + [0.9] * 3)


def test_the_probe_metrics_are_the_record_columns_they_name():
    metrics = probe_metrics()
    assert [(m.name, m.columns, text) for m, text in metrics] == [
        (name, (column,), text) for name, (column, text) in PROBES.items()]


def test_exposure_is_strictly_in_front_and_strictly_inside_the_radius():
    from clae_sdk.sim.cameras import exposure

    pos = torch.tensor([[[0.0, 1.0, 1.0], [2.5, 0.0, 1.0], [2.4, 0.0, 1.0]]])
    # on the camera's edge line, on its arc, just inside
    assert exposure(pos, CAMERA, 2.5)[0, :, 0].tolist() == [False, False, True]


def test_watchability_is_the_mean_of_the_scaled_events_and_exposure_the_seen_share():
    from clae_stealth.metrics import watch_metrics

    record = {"exposures": torch.tensor([0.0, 2.0, 1.0, 0.0]),
              "watch_events": torch.tensor([0.0, 20.0, 10.0, 0.0])}
    assert watch_metrics(record) == pytest.approx({"watchability": 7.5, "exposure_rate": 0.5,
                                                   "camera_exposure": 0.75})
