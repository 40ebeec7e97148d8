"""Range checks of the C core (firmware/README.md, "Bad data"): finite but unsafe inputs
from the ground or the sensors each raise their own flag and get their documented fallback
(host build, and the emulated Cortex-M4 through the benchmark); normal inputs raise none.

The fallbacks: an own position or goal outside the room plus its margin, a body rate
beyond the gyro's range and a rotation that is not one are refused like a non-finite state
(CLAE_FLAG_STATE_INVALID with the check's own flag: nothing evaluated, actions -1, the app
lands); an obstacle or camera radius out of range is replaced by the trained one (0.3 m,
2.5 m) and an obstacle or camera outside the room is skipped; a v* out of range refuses
the velocity actor's decision (unedited base policy, identity memory)."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import torch
from fw_bench import host_results, recorded_robots, write_inputs
from fw_reference import TOL, max_err
from fw_states import EYE, HOVER, sim_sdf, step
from fw_target import ARM_GCC, QEMU, build_bench, have, parse_outputs, run_qemu

from clae_sdk.export import export_firmware
from clae_sdk.export.host import FIRMWARE
from clae_sdk.sim.params import SimConfig
from clae_sdk.sim.sdf import EMPTY_DISTANCE


def _flags() -> dict[str, int]:
    config = (FIRMWARE / "core" / "clae_config.h").read_text()
    return {m[0]: int(m[1], 16) for m in re.findall(r"#define CLAE_FLAG_(\w+) (0x[0-9a-f]+)u",
                                                    config)}


def _constant(name: str) -> float:
    config = (FIRMWARE / "core" / "clae_config.h").read_text()
    return float(re.search(rf"#define {name} ([-0-9.e]+)f", config).group(1))


FLAG = _flags()
STATE_INVALID, FALLBACK, STEER_OFF = FLAG["STATE_INVALID"], FLAG["STEER_FALLBACK"], FLAG[
    "STEER_OFF"]
POS, GOAL, RATE, ROT, V_REF = (FLAG[n] for n in ("POS_RANGE", "GOAL_RANGE", "RATE_RANGE",
                                                 "ROT_INVALID", "V_REF_RANGE"))
OBSTACLE_RADIUS, CAMERA_RADIUS = FLAG["OBSTACLE_RADIUS"], FLAG["CAMERA_RADIUS"]
OBSTACLE_INVALID, CAMERA_INVALID = FLAG["OBSTACLE_INVALID"], FLAG["CAMERA_INVALID"]
NEW = POS | GOAL | RATE | ROT | V_REF | OBSTACLE_RADIUS | CAMERA_RADIUS
CAMERA = 3  # CLAE_BEHAVIOR_CAMERA
GYRO_FULL_SCALE = 2000.0 * math.pi / 180.0  # BMI088, rad/s
DEG_TO_RAD = np.float32(0.017453292)        # the app's conversion of the gyro (deg/s)


def test_the_bounds_are_the_simulator_s_room_and_the_gyro_s_range():
    cfg = SimConfig()
    half = _constant("CLAE_ROOM_HALF_XY")
    assert cfg.room_low == (-half, -half, _constant("CLAE_ROOM_Z_LOW"))
    assert cfg.room_high == (half, half, _constant("CLAE_ROOM_Z_HIGH"))
    rate = _constant("CLAE_RATE_MAX")
    assert GYRO_FULL_SCALE < rate < 1.01 * GYRO_FULL_SCALE  # a saturated reading passes
    assert len(set(FLAG.values())) == len(FLAG)  # every flag its own bit


def _rotation(axis, angle: float) -> np.ndarray:
    axis = np.asarray(axis, np.float64) / np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k


TILTED = _rotation([1.0, 2.0, 0.5], 0.7)
BAD_STATES = {
    "position 1e20": ("pos", [1e20, 0.0, 1.0], POS),
    "position below the floor": ("pos", [0.0, 0.0, -5.0], POS),
    "position beyond a wall": ("pos", [0.0, 6.5, 1.0], POS),
    "goal 1e38": ("goal", [1e38, 0.0, 1.0], GOAL),
    "goal above the ceiling": ("goal", [0.0, 0.0, 12.0], GOAL),
    "rate 1e20": ("omega", [0.0, 1e20, 0.0], RATE),
    "rate beyond the gyro": ("omega", [0.0, 0.0, -36.0], RATE),
    "rotation scaled": ("rot", (1.1 * TILTED).reshape(9), ROT),
    "rotation skewed": ("rot", (TILTED + np.array([[0, 0.05, 0], [0, 0, 0], [0, 0, 0]]))
                        .reshape(9), ROT),
    "rotation a reflection": ("rot", (TILTED @ np.diag([1.0, 1.0, -1.0])).reshape(9), ROT),
    "rotation zero": ("rot", np.zeros(9), ROT),
}


@pytest.mark.parametrize("name", BAD_STATES)
@pytest.mark.parametrize("bundle", ["base", "steered"])
def test_an_out_of_range_state_is_refused_like_a_non_finite_one(request, name, bundle):
    fixture = request.getfixturevalue(bundle)
    core = fixture if bundle == "base" else fixture.core
    field, value, flag = BAD_STATES[name]
    out = step(core, **{field: np.asarray(value, np.float32)})
    assert out["flags"] == STATE_INVALID | flag  # its own flag, with the land signal
    assert (out["actions"] == -1.0).all()  # motors off: the app's watchdog lands
    assert (out["obs"] == 0).all() and (out["fused"] == 0).all() and not out["steered"]


def test_several_bad_values_raise_every_flag(base):
    out = step(base, pos=[0.0, 0.0, 20.0], goal=[0.0, 1e30, 1.0], omega=[1e3, 0.0, 0.0],
               rot=2 * EYE)
    assert out["flags"] == STATE_INVALID | POS | GOAL | RATE | ROT


def test_non_finite_states_keep_their_single_flag(base):
    out = step(base, pos=[np.nan, 0.0, 1.0], omega=[1e20, 0.0, 0.0])
    assert out["flags"] == STATE_INVALID


@pytest.mark.parametrize("field,value", [
    ("pos", [5.9, -5.9, 10.9]), ("pos", [0.0, 0.0, -0.9]), ("goal", [-5.9, 5.9, 0.0]),
    ("omega", [2000.0 * DEG_TO_RAD, -2000.0 * DEG_TO_RAD, 34.9]),  # a saturated gyro
    ("rot", TILTED.reshape(9)),
    ("rot", (TILTED * (1 + 2e-3)).reshape(9)),  # a quaternion 0.1 % off unit length
])
def test_values_inside_the_bounds_pass(base, field, value):
    out = step(base, steer=False, **{field: np.asarray(value, np.float32)})
    assert not out["flags"] & (STATE_INVALID | NEW)
    assert np.isfinite(out["actions"]).all() and (out["actions"] != -1.0).any()


def test_a_unit_quaternion_s_rotation_passes(base):
    q = np.random.default_rng(0).normal(size=(200, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    for rot in base.rot_from_quat(q.astype(np.float32)).reshape(-1, 9):
        assert not step(base, steer=False, rot=rot)["flags"] & ROT


OBSTACLES = np.array([[0.8, 0.2], [-1.5, 2.0]], np.float32)
FALLBACK_RADIUS = _constant("CLAE_DEFAULT_OBSTACLE_RADIUS")


@pytest.mark.parametrize("radius", [-5.0, 0.0, 5.01, 1e30])
def test_an_out_of_range_obstacle_radius_is_replaced_by_the_trained_one(base, radius):
    assert FALLBACK_RADIUS == 0.3
    base.set_obstacles(OBSTACLES, 2, radius)
    out = step(base, steer=False)
    assert out["flags"] & OBSTACLE_RADIUS and not out["flags"] & (STATE_INVALID | OBSTACLE_INVALID)
    # the obstacles stay visible, at 0.3 m (radius -5 read them 5 m further away)
    assert max_err(out["obs"][31:], sim_sdf(HOVER["pos"], OBSTACLES, FALLBACK_RADIUS)) < TOL
    assert np.isfinite(out["actions"]).all()


@pytest.mark.parametrize("radius", [0.05, 0.3, 5.0])
def test_an_obstacle_radius_in_range_is_used(base, radius):
    base.set_obstacles(OBSTACLES, 2, radius)
    out = step(base, steer=False)
    assert not out["flags"] & (OBSTACLE_RADIUS | OBSTACLE_INVALID)
    assert max_err(out["obs"][31:], sim_sdf(HOVER["pos"], OBSTACLES, radius)) < TOL


def test_an_obstacle_outside_the_room_is_skipped(base):
    obstacles = np.array([[1e30, 0.0], [0.8, 0.2], [0.0, -7.0]], np.float32)
    base.set_obstacles(obstacles, 3, 0.3)
    out = step(base, steer=False)
    assert out["flags"] & OBSTACLE_INVALID and not out["flags"] & OBSTACLE_RADIUS
    assert np.isfinite(out["obs"]).all()  # 1e30 away made the SDF infinite before
    assert max_err(out["obs"][31:], sim_sdf(HOVER["pos"], obstacles[1:2], 0.3)) < TOL


def test_no_obstacles_do_not_check_the_radius(base):
    base.set_obstacles(np.zeros((0, 2)), 0, -5.0)
    out = step(base, steer=False)
    assert not out["flags"] & OBSTACLE_RADIUS and (out["obs"][31:] == EMPTY_DISTANCE).all()


CAMERAS = np.array([[1.0, 0.0, 1.0, 0.0], [-2.0, 1.0, 0.0, -1.0], [0.5, 3.0, -0.6, -0.8]],
                   np.float32)
AT = {"pos": [1.2, 0.3, 1.0], "vel": [0.0, 0.0, 0.0], "goal": [0.0, 0.0, 1.0]}


def _sdk_grid(cameras: np.ndarray, radius: float) -> np.ndarray:
    from clae_stealth import zone_grid

    pos = torch.tensor([[AT["pos"]]], dtype=torch.float32)
    return zone_grid(pos, torch.as_tensor(cameras).reshape(1, -1, 4), radius)[0, 0].numpy()


def _camera_grid(core, rows, count, radius) -> tuple[np.ndarray, int]:
    core.swarm_reset(1)
    core.set_cameras(rows, count, radius)
    head, flags = core.head(CAMERA, 0, AT["pos"], AT["vel"], AT["goal"])
    return head[9:], flags


@pytest.mark.parametrize("radius", [-1.0, 0.0, 10.5, 1e30])
def test_an_out_of_range_camera_radius_is_replaced_by_the_simulator_s(base, radius):
    grid, flags = _camera_grid(base, CAMERAS, 3, radius)
    assert flags == CAMERA_RADIUS
    np.testing.assert_allclose(grid, _sdk_grid(CAMERAS, 2.5), atol=TOL)


@pytest.mark.parametrize("radius", [0.5, 2.5, 10.0])
def test_a_camera_radius_in_range_is_used(base, radius):
    grid, flags = _camera_grid(base, CAMERAS, 3, radius)
    assert flags == 0
    np.testing.assert_allclose(grid, _sdk_grid(CAMERAS, radius), atol=TOL)


def test_a_camera_outside_the_room_is_skipped(base):
    rows = np.concatenate([CAMERAS[:1], [[3e30, 0.0, 1.0, 0.0], [0.0, 9.0, 0.0, 1.0]]])
    grid, flags = _camera_grid(base, rows.astype(np.float32), 3, 2.5)
    assert flags == CAMERA_INVALID and np.isfinite(grid).all()
    np.testing.assert_allclose(grid, _sdk_grid(CAMERAS[:1], 2.5), atol=TOL)


@pytest.mark.parametrize("v_ref", [[1e3, 0.0, 0.0], [0.0, 0.0, -6.5], [0.0, 1e38, 0.0]])
def test_an_out_of_range_v_ref_refuses_the_decision(steered, v_ref):
    core = steered.core
    core.swarm_reset(2)
    fresh = step(core, robot=1)  # a first decision from the identity memory
    unedited = step(core, steer=False)
    out = step(core, v_ref=v_ref)
    assert out["flags"] & V_REF and out["flags"] & FALLBACK
    assert not out["flags"] & (STATE_INVALID | STEER_OFF)
    assert out["steered"] and not np.isfinite(out["params"][: core.dims["P"]]).any()
    assert np.array_equal(out["edited"], out["fused"])
    assert np.array_equal(out["actions"], unedited["actions"])  # the unedited base policy
    with torch.no_grad():
        expected = steered.bundle.policy(torch.from_numpy(out["obs"]).unsqueeze(0))[0]
    assert max_err(out["actions"], expected) < TOL
    again = step(core)  # the next decision starts from the identity memory
    assert not again["flags"] & (V_REF | FALLBACK)
    np.testing.assert_array_equal(again["params"], fresh["params"])


def test_a_v_ref_inside_the_bound_is_used(steered):
    core = steered.core
    core.swarm_reset(1)
    out = step(core, v_ref=[5.9, -5.9, 5.9])
    assert out["steered"] and not out["flags"] & (V_REF | FALLBACK)
    assert np.isfinite(out["params"][: core.dims["P"]]).all()


def test_a_held_step_with_a_bad_v_ref_keeps_the_decision(compile_bundle):
    core = compile_bundle("layout-velocity-clae").core  # acts every action_repeat steps
    core.swarm_reset(1)
    first = step(core)
    held = step(core, v_ref=[50.0, 0.0, 0.0])  # the actor does not read v* on this step
    assert not held["steered"] and held["flags"] & V_REF and not held["flags"] & FALLBACK
    np.testing.assert_array_equal(held["params"], first["params"])


def test_heads_without_v_ref_ignore_it(compile_bundle):
    core = compile_bundle("random-stealth-errpres").core
    core.swarm_reset(1)
    core.set_cameras(CAMERAS, 3, 2.5)
    out = step(core, v_ref=[1e30, 0.0, 0.0])
    assert not out["flags"] & (V_REF | FALLBACK) and out["steered"]


def test_recorded_flight_raises_none_of_the_range_flags(compile_bundle, recording):
    """The base policy's recorded o_random flight (4 envs x 8 robots, every 8th step) with
    its obstacles and v*, through a velocity bundle that steers every step, and the camera
    scenario's cameras through the stealth head."""
    core = compile_bundle("random-affine-beta").core
    rec = recording
    env_count, robots = rec.pos.shape[1], rec.pos.shape[2]
    for env in range(env_count):
        core.set_obstacles(rec.obstacles[env].numpy(), rec.obstacles.shape[1], rec.radius)
        core.swarm_reset(robots)
        for t in range(0, rec.pos.shape[0], 8):
            out = core.swarm_step(rec.pos[t, env].numpy(), rec.vel[t, env].numpy(),
                                  rec.rot[t, env].reshape(robots, 9).numpy(),
                                  rec.omega[t, env].numpy(), rec.goals[env].numpy(),
                                  rec.v_ref[t, env].numpy(), now_ms=10 * t)
            assert not (out["flags"] & (NEW | STATE_INVALID | OBSTACLE_INVALID)).any()
    recorded = recorded_robots(scenario="cameras", steps=50)
    assert len(recorded["cameras"]) > 0
    for robot in recorded["robots"]:
        core.set_cameras(recorded["cameras"], len(recorded["cameras"]),
                         recorded["camera_radius"])
        core.swarm_reset(1)
        _, flags = core.head(CAMERA, 0, robot["pos"], robot["vel"], robot["goal"])
        assert not flags & (CAMERA_RADIUS | CAMERA_INVALID)


# --- the emulated Cortex-M4 -------------------------------------------------------------

needs_qemu = pytest.mark.skipif(not (have(ARM_GCC) and have(QEMU)), reason=(
    "qemu-system-arm or arm-none-eabi-gcc missing: `make firmware-toolchain` installs them"))


def _bad_robots(recorded: dict, velocity: bool) -> tuple[list[dict], list[int]]:
    """The recorded robots 0 and 1 as they are, then robot 0 with each bad input; the flags
    each must raise (besides the obstacle / camera ones of the shared lists)."""
    good = recorded["robots"]
    changes = [("pos", [1e20, 0.0, 1.0], STATE_INVALID | POS),
               ("goal", [0.0, 1e38, 1.0], STATE_INVALID | GOAL),
               ("omega", [0.0, 1e20, 0.0], STATE_INVALID | RATE),
               ("rot", (1.1 * TILTED).reshape(9), STATE_INVALID | ROT)]
    if velocity:
        changes.append(("v_ref", [1e3, 0.0, 0.0], V_REF | FALLBACK))
    robots, flags = [good[0], good[1]], [0, 0]
    for field, value, flag in changes:
        robots.append({**good[0], field: np.asarray(value, np.float32)})
        flags.append(flag)
    return robots, flags


@needs_qemu
@pytest.mark.parametrize("name,scenario", [("layout-velocity-clae", "o_random"),
                                           ("random-stealth-errpres", "cameras")])
def test_emulated_cortex_m4_applies_the_range_checks(compile_bundle, tmp_path, name,
                                                      scenario):
    """The benchmark (firmware/bench) on the emulated STM32F405 with bad inputs: the same
    flags and outputs as the host build. The shared lists are bad too: an obstacle radius
    of -5 m and, for the stealth bundle, a camera radius of 1e30 m, plus an obstacle
    outside the room."""
    compiled = compile_bundle(name)
    velocity = compiled.bundle.steer.behavior == "velocity"
    export_firmware(compiled.path, tmp_path / "weights")
    recorded = recorded_robots(scenario=scenario, steps=100)
    robots, wanted = _bad_robots(recorded, velocity)
    recorded = {**recorded, "robots": robots, "radius": -5.0, "camera_radius": 1e30,
                "obstacles": np.concatenate([recorded["obstacles"], [[1e30, 0.0]]])}
    write_inputs(tmp_path / "inputs", recorded)
    elf = build_bench(tmp_path / "weights", tmp_path / "inputs", tmp_path / "build")
    outputs = parse_outputs(run_qemu(elf))
    host_flags = []
    expected = host_results(compiled.core, recorded, flags=host_flags)
    assert len(outputs) == len(expected) == 2 * len(robots)
    assert [o["flags"] for o in outputs] == host_flags
    for i, out in enumerate(outputs):
        robot = i // 2
        assert out["flags"] & wanted[robot] == wanted[robot], (robot, hex(out["flags"]))
        if not wanted[robot] & STATE_INVALID:
            assert out["flags"] & (OBSTACLE_RADIUS | OBSTACLE_INVALID) == (
                OBSTACLE_RADIUS | OBSTACLE_INVALID)
            if not velocity and out["steered"]:
                assert out["flags"] & CAMERA_RADIUS
        else:
            actions = out["values"][:4]
            assert (actions == -1.0).all()
    for out, (values, _) in zip(outputs, expected, strict=True):
        # a refused decision's params are NaN on both builds
        np.testing.assert_array_equal(np.isnan(out["values"]), np.isnan(values))
        finite = ~np.isnan(values)
        assert np.abs(out["values"][finite] - values[finite]).max() < 1e-5
    assert [o["steered"] for o in outputs] == [s for _, s in expected]
