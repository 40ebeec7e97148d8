"""Bad data as firmware/README.md documents it: non-finite inputs, fewer than two (or stale)
neighbours, out-of-range or non-finite obstacles."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from fw_bundles import VELOCITY_STEER
from fw_reference import TOL, max_err
from fw_rollout import CSwarm, new_sim
from fw_states import HOVER, sim_sdf, step

from clae_sdk.export.limits import LIMITS
from clae_sdk.sim.sdf import EMPTY_DISTANCE

STATE_INVALID, FEW, DROPPED, COUNT, INVALID, FALLBACK, BASE_NONFINITE, STEER_OFF = (
    0x1, 0x2, 0x4, 0x8, 0x10, 0x20, 0x40, 0x80)
MAX_OBSTACLES = LIMITS["CLAE_MAX_OBSTACLES"]


@pytest.mark.parametrize("field,index,value", [("pos", 0, np.nan), ("vel", 2, np.inf),
                                               ("rot", 4, -np.inf), ("omega", 1, np.nan),
                                               ("goal", 2, np.nan)])
def test_non_finite_self_state_turns_motors_off(base, field, index, value):
    bad = np.array(HOVER[field], np.float32)
    bad[index] = value
    out = step(base, **{field: bad})
    assert out["flags"] == STATE_INVALID
    assert (out["actions"] == -1.0).all()


def test_non_finite_steering_falls_back_to_the_unedited_base_policy(steered):
    core = steered.core
    unedited = step(core, steer=False)
    assert unedited["flags"] & STEER_OFF
    out = step(core, v_ref=[np.nan, 0.0, 0.0])
    assert out["flags"] & FALLBACK and not out["flags"] & BASE_NONFINITE
    assert not np.isfinite(out["params"][: core.dims["P"]]).all()
    assert np.array_equal(out["edited"], out["fused"])
    assert np.array_equal(out["actions"], unedited["actions"])
    with torch.no_grad():  # and that is what torch's edit does with non-finite params
        obs = torch.from_numpy(out["obs"]).unsqueeze(0)
        expected = steered.bundle.policy(obs)[0]
    assert max_err(out["actions"], expected) < TOL


def test_steering_memory_resets_to_identity_after_a_fallback_or_a_pause(steered):
    core = steered.core
    core.swarm_reset(2)
    fresh = step(core)
    moved = step(core)
    assert not np.array_equal(moved["params"], fresh["params"])  # the memory matters
    for interruption in ({"v_ref": [np.nan, 0.0, 0.0]}, {"steer": False}):
        step(core)
        step(core, **interruption)
        assert np.array_equal(step(core)["params"], fresh["params"])


def test_no_neighbours_gives_zero_rows_like_the_simulator(base):
    sim = new_sim(seed=2, num_drones=1)
    swarm = CSwarm(base, sim)
    out = swarm.step(sim, None, 0, steer=False)
    assert out["neighbors"][0] == 0 and out["flags"][0] & FEW
    assert (out["obs"][0, 19:31] == 0).all()
    assert max_err(out["obs"], sim.obs[0]) < TOL


def test_one_neighbour_fills_the_first_row_like_the_simulator(base):
    sim = new_sim(seed=2, num_drones=2)
    out = CSwarm(base, sim).step(sim, None, 0, steer=False)
    assert (out["neighbors"] == 1).all() and (out["flags"] & FEW).all()
    assert (out["obs"][:, 25:31] == 0).all()
    assert max_err(out["obs"], sim.obs[0]) < TOL


def test_stale_neighbours_are_dropped_and_never_used(base):
    base.swarm_reset(1, timeout_ms=200)
    assert base.hear(0, 5, [0.5, 0.0, 1.0], [0.0, 0.0, 0.0], now_ms=1000) == 0
    assert base.hear(0, 6, [0.0, 0.7, 1.0], [0.0, 0.0, 0.0], now_ms=1150) == 0
    fresh = step(base, now_ms=1200, steer=False)
    assert fresh["neighbors"] == 2 and not fresh["flags"] & DROPPED
    half = step(base, now_ms=1300, steer=False)  # robot 5 is now 300 ms old
    assert half["neighbors"] == 1 and half["flags"] & DROPPED and half["flags"] & FEW
    np.testing.assert_array_equal(half["obs"][19:22], np.float32([0.0, 0.7, 0.0]))
    assert (half["obs"][25:31] == 0).all()
    gone = step(base, now_ms=5000, steer=False)
    assert gone["neighbors"] == 0 and (gone["obs"][19:31] == 0).all()


def test_non_finite_neighbour_states_are_rejected(base):
    base.swarm_reset(1)
    assert base.hear(0, 3, [np.nan, 0.0, 1.0], [0.0, 0.0, 0.0], now_ms=0) == -1
    assert base.hear(0, 4, [0.3, 0.0, 1.0], [np.inf, 0.0, 0.0], now_ms=0) == -1
    out = step(base, now_ms=0, steer=False)
    assert out["neighbors"] == 0 and (out["obs"][19:31] == 0).all()


def test_no_obstacles_reads_the_empty_distance(base):
    assert base.set_obstacles(np.zeros((0, 2)), 0, 0.3) == 0
    out = step(base, steer=False)
    assert not out["flags"] & (COUNT | INVALID)
    assert (out["obs"][31:] == EMPTY_DISTANCE).all()
    assert (sim_sdf(HOVER["pos"], np.zeros((0, 2)), 0.3) == EMPTY_DISTANCE).all()


def test_negative_obstacle_count_stores_none(base):
    assert base.set_obstacles(np.array([[0.5, 0.0]]), -3, 0.3) == COUNT
    assert (step(base, steer=False)["obs"][31:] == EMPTY_DISTANCE).all()


def test_too_many_obstacles_keeps_the_first_32(base):
    gen = np.random.default_rng(0)
    obstacles = gen.uniform(-4, 4, (40, 2)).astype(np.float32)
    obstacles[35] = [0.05, 0.0]  # nearest of all, but beyond the limit
    assert base.set_obstacles(obstacles, 40, 0.2) == COUNT
    out = step(base, steer=False)
    expected = sim_sdf(HOVER["pos"], obstacles[:MAX_OBSTACLES], 0.2)
    assert max_err(out["obs"][31:], expected) < TOL


@pytest.mark.parametrize("count", [-1, 33, 1_000_000])
def test_a_corrupted_obstacle_count_is_clamped_at_every_step(base, count):
    obstacles = np.tile(np.array([[1.0, 0.5]], np.float32), (MAX_OBSTACLES, 1))
    base.set_obstacles(obstacles, count, 0.3, raw=True)
    out = step(base, steer=False)
    assert out["flags"] & COUNT
    expected = (np.full(9, EMPTY_DISTANCE) if count < 0
                else sim_sdf(HOVER["pos"], obstacles, 0.3))
    assert max_err(out["obs"][31:], expected) < TOL


def test_non_finite_obstacles_are_skipped(base):
    obstacles = np.array([[np.nan, 0.0], [1.0, 0.0], [0.0, np.inf]], np.float32)
    base.set_obstacles(obstacles, 3, 0.3)
    out = step(base, steer=False)
    assert out["flags"] & INVALID and np.isfinite(out["actions"]).all()
    assert max_err(out["obs"][31:], sim_sdf(HOVER["pos"], obstacles[1:2], 0.3)) < TOL


def test_non_finite_radius_ignores_every_obstacle(base):
    base.set_obstacles(np.array([[1.0, 0.0]]), 1, np.nan)
    out = step(base, steer=False)
    assert out["flags"] & INVALID
    assert (out["obs"][31:] == EMPTY_DISTANCE).all()


@pytest.fixture
def repeated(compile_bundle):
    """A bundle whose actor acts every few steps (the shipped velocity bundles' setting)."""
    compiled = compile_bundle("layout-velocity-clae")
    compiled.core.swarm_reset(2)
    compiled.core.set_obstacles(np.array([[2.0, 0.0]]), 1, 0.3)
    return compiled.core


def _moving(core, t: int, robot: int = 0, **changes):
    return step(core, robot, now_ms=10 * t, vel=[0.1 + 0.02 * t, 0.0, 0.0], **changes)


def test_the_actor_acts_every_action_repeat_steps_and_its_params_are_held(repeated):
    core = repeated
    k = core.dims["action_repeat"]
    assert k == VELOCITY_STEER["action_repeat"] > 1
    outs = [_moving(core, t) for t in range(2 * k + 1)]
    assert [o["steered"] for o in outs] == ([1] + [0] * (k - 1)) * 2 + [1]
    for t, out in enumerate(outs):
        np.testing.assert_array_equal(out["params"], outs[t - t % k]["params"])
        assert not out["flags"] & FALLBACK
    assert not np.array_equal(outs[k]["params"], outs[0]["params"])  # a new decision
    assert not np.array_equal(outs[1]["edited"], outs[0]["edited"])  # each step's own x


def test_a_pause_or_a_non_finite_decision_restarts_the_actor_from_the_identity(repeated):
    core = repeated
    k = core.dims["action_repeat"]
    fresh = _moving(core, 0, robot=1)  # a robot's first decision: identity memory
    for t in range(3):
        _moving(core, t)
    paused = _moving(core, 3, steer=False)
    assert paused["flags"] & STEER_OFF and not paused["steered"]
    resumed = _moving(core, 0)  # the same inputs as robot 1's first step
    assert resumed["steered"]
    np.testing.assert_array_equal(resumed["params"], fresh["params"])
    bad = _moving(core, 1, v_ref=[np.nan, 0.0, 0.0])  # held: the actor does not run
    assert not bad["steered"] and not bad["flags"] & FALLBACK
    for t in range(2, k):
        _moving(core, t)
    decision = _moving(core, k, v_ref=[np.nan, 0.0, 0.0])  # the actor runs on a NaN head
    assert decision["steered"] and decision["flags"] & FALLBACK
    for t in range(k + 1, 2 * k):  # the non-finite params are held: unedited, flagged
        out = _moving(core, t)
        assert not out["steered"] and out["flags"] & FALLBACK
        assert np.array_equal(out["edited"], out["fused"])
    again = _moving(core, 0)  # the next decision starts from the identity memory
    assert again["steered"] and not again["flags"] & FALLBACK
    np.testing.assert_array_equal(again["params"], fresh["params"])
