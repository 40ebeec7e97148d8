"""Camera exposure, zone distances, penalties, motion columns and Watchability, by hand."""

import math
from types import SimpleNamespace

import pytest
import torch
from clae_stealth import StealthBehavior, StealthConfig, margin_penalty, zone_grid
from clae_stealth.motion import clearance, collision_risk, goal_speed, lateral_speed, turn_rate

from clae_sdk.sim.cameras import exposure, zone_distance

# one camera at the origin looking along +x, radius 2.5 m
CAMERA = torch.tensor([[[0.0, 0.0, 1.0, 0.0]]])
R = 2.5


def at(*xy):
    """[1, N, 3] positions at height 1 m."""
    return torch.tensor([[[x, y, 1.0] for x, y in xy]])


def test_exposure_needs_the_radius_and_the_facing_half_plane():
    pos = at((1.0, 0.5),    # in front, inside the radius: exposed
             (3.0, 0.0),    # in front, outside the radius
             (-1.0, 0.0),   # inside the radius but behind the camera
             (0.5, -2.0),   # in front, inside (|(0.5, -2)| = 2.06)
             (10.0, 10.0))  # outside every camera
    assert exposure(pos, CAMERA, R)[0, :, 0].tolist() == [True, False, False, True, False]


def test_zone_distance_signs_and_values():
    xy = torch.tensor([[[1.0, 0.0], [4.0, 0.0], [-1.0, 0.0], [1.0, 2.0]]])
    d = zone_distance(xy, CAMERA, R)[0, :, 0]
    # inside: nearest boundary is the straight edge x = 0 at 1 m (arc at 1.5 m)
    assert float(d[0]) == pytest.approx(-1.0)
    assert float(d[1]) == pytest.approx(1.5)     # in front, 1.5 m beyond the arc
    assert float(d[2]) == pytest.approx(1.0)     # behind: 1 m from the edge
    assert float(d[3]) == pytest.approx(math.sqrt(5.0) - R)  # inside, arc nearer than edge


def test_two_cameras_take_the_nearest_boundary_and_grid_layout():
    cams = torch.tensor([[[0.0, 0.0, 1.0, 0.0], [10.0, 0.0, -1.0, 0.0]]])
    pos = at((5.0, 0.0))
    grid = zone_grid(pos, cams, R, step=0.1)
    assert grid.shape == (1, 1, 9)
    # x outer, y inner: the points at x = 4.9, 5.0, 5.1 (y = 0) are 2.4, 2.5, 2.4 outside
    assert grid[0, 0, [1, 4, 7]].tolist() == pytest.approx([2.4, 2.5, 2.4], abs=1e-5)


def test_margin_penalty():
    d = torch.tensor([-0.3, 0.0, 0.25, 0.5, 2.0])
    assert margin_penalty(d, 0.5, 2.0).tolist() == pytest.approx([1.0, 1.0, 0.25, 0.0, 0.0])


def _state(pos, vel, goals, tick=0, cameras=CAMERA, obstacles=None):
    obstacles = torch.zeros(1, 0, 2) if obstacles is None else obstacles
    return SimpleNamespace(pos=pos, vel=vel, goals=goals, cameras=cameras, camera_radius=R,
                           obstacles=obstacles, obstacle_radius=0.3,
                           tick=torch.tensor([tick]), control_dt=0.01)


def test_motion_columns():
    pos, goals = at((0.0, 0.0), (5.0, 5.0)), at((3.0, 0.0), (5.0, 8.0))
    vel = torch.tensor([[[1.0, 2.0, 0.0], [0.0, -1.0, 0.5]]])
    state = _state(pos, vel, goals, obstacles=torch.tensor([[[0.0, 1.0]]]))
    assert goal_speed(state)[0].tolist() == pytest.approx([1.0, -1.0])
    assert lateral_speed(state)[0].tolist() == pytest.approx([2.0, 0.0])
    assert clearance(state)[0].tolist() == pytest.approx([0.7, math.hypot(5.0, 4.0) - 0.3])
    assert collision_risk(state)[0].tolist() == pytest.approx([0.0, 0.0])
    close = _state(at((0.0, 0.0), (0.2, 0.0)), vel, goals)
    risk = 1.0 - (0.2 - 0.092) / 0.5
    assert collision_risk(close)[0].tolist() == pytest.approx([risk, risk])
    quarter = turn_rate(torch.tensor([[[1.0, 0.0]]]), torch.tensor([[[0.0, 1.0]]]), 0.01)
    assert float(quarter) == pytest.approx(math.pi / 2 / 0.01)
    hovering = turn_rate(torch.tensor([[[0.01, 0.0]]]), torch.tensor([[[0.0, 1.0]]]), 0.01)
    assert float(hovering) == 0.0


def test_watchability_counts_robot_camera_events_per_episode():
    # a 3-step episode (0.03 s at 100 Hz), two robots, two cameras facing each other
    behavior = StealthBehavior(StealthConfig(episode_seconds=0.03))
    cams = torch.tensor([[[0.0, 0.0, 1.0, 0.0], [4.0, 0.0, -1.0, 0.0]]])
    goals = at((9.0, 9.0), (9.0, 9.0))
    seen_by_both, seen_by_one, unseen = (2.0, 0.0), (1.0, 0.5), (9.0, 9.0)
    steps = [at(seen_by_one, unseen), at(seen_by_one, seen_by_both), at(unseen, unseen)]
    context, columns = None, {}
    for tick, pos in enumerate(steps):
        state = _state(pos, torch.zeros_like(pos), goals, tick=tick, cameras=cams)
        context = context or behavior.reset(state, SimpleNamespace(
            cameras=cams, goals=goals, starts=steps[0]))
        for name, value in behavior.record_columns(state, context).items():
            columns.setdefault(name, []).append(value)
    record = {name: torch.stack(v).flatten(0, 2) for name, v in columns.items()}
    metrics = behavior.metrics(record)
    assert metrics["watchability"] == pytest.approx(1 + 1 + 2)  # events in the episode
    assert metrics["exposure_rate"] == pytest.approx(3 / 6)
    assert metrics["camera_exposure"] == pytest.approx(4 / 6)
