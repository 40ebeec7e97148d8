"""The C behavior heads against the SDK's: formation (FormationBehavior.head, 25 values)
and camera / stealth (StealthBehavior.head, 18 values) on recorded simulator states (base
policy and random actions) and random states, within 1e-5; the teammates' edge cases
(stale, fewer than 3, other groups, ties) and the camera list's (count out of range,
non-finite rows or radius, none at all); the head sizes of the exporter, the SDK and the
core agree.

The C heads are called directly (clae_host_head: any behavior id, whatever the compiled
model): robot i's teammates come from its neighbour table, filled as the P2P broadcast
would (every other robot's state and group), the cameras from the shared camera list."""

from __future__ import annotations

import itertools
import re
from types import SimpleNamespace

import numpy as np
import pytest
import torch
from fw_reference import TOL

from clae_sdk.export.host import FIRMWARE
from clae_sdk.export.limits import BEHAVIORS, LIMITS
from clae_sdk.plugins import get

FEW_TEAMMATES, CAMERA_COUNT, CAMERA_INVALID, DROPPED = 0x100, 0x200, 0x400, 0x4
MAX_CAMERAS = LIMITS["CLAE_MAX_CAMERAS"]
CAMERA_EMPTY = 10.0
TIE = 1e-6  # m: teammates this close in distance are a tie (C and torch differ by an ulp)
STEPS = 300
PHI = slice(9, 24)  # formation head: phi_1..3, 3 rows of 5


def behavior_id(name: str) -> int:
    """The C id (clae_config.h) of an SDK behavior name, through limits.BEHAVIORS."""
    config = (FIRMWARE / "core" / "clae_config.h").read_text()
    macro = BEHAVIORS[name][0]
    return int(re.search(rf"#define {macro} (\d+)", config).group(1))


FORMATION, CAMERA = behavior_id("formation"), behavior_id("stealth")


@pytest.fixture(scope="module")
def core(compile_bundle):
    return compile_bundle("shipped-base_policy").core  # the heads do not use the model


def c_heads(core, behavior: int, pos, vel, goals, groups=None, side: float = 0.5,
            now_ms: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """[N, head] C heads and [N] flags of one env: robot i hears every other robot j (peer
    id j, its group) at now_ms, then evaluates its head."""
    pos, vel, goals = (np.asarray(x, np.float32) for x in (pos, vel, goals))
    n = len(pos)
    groups = np.zeros(n, int) if groups is None else np.asarray(groups)
    core.swarm_reset(n)
    for i in range(n):
        core.set_formation(i, int(groups[i]), side)
        for j in range(n):
            if j != i:
                assert core.hear(i, j, pos[j], vel[j], now_ms, group=int(groups[j])) == 0
    rows = [core.head(behavior, i, pos[i], vel[i], goals[i], now_ms=now_ms) for i in range(n)]
    return np.stack([h for h, _ in rows]), np.array([f for _, f in rows])


def formation_error(c: np.ndarray, t: np.ndarray) -> tuple[float, int]:
    """Largest |C - torch| of formation heads [M, 25], teammates tied in torch's distance
    (within TIE) matched in either order; and how many heads needed a tie reordered."""
    worst, reordered = 0.0, 0
    for ch, th in zip(c.astype(np.float64), t.astype(np.float64), strict=True):
        rest = max(np.abs(ch[:9] - th[:9]).max(), abs(ch[24] - th[24]))
        c_phi, t_phi = ch[PHI].reshape(3, 5), th[PHI].reshape(3, 5)
        best = None
        for order in itertools.permutations(range(3)):
            if all(abs(t_phi[k, 0] - t_phi[order[k], 0]) <= TIE for k in range(3)):
                err = np.abs(c_phi - t_phi[list(order)]).max()
                if best is None or err < best[0]:
                    best = (err, order != (0, 1, 2))
        worst = max(worst, rest, best[0])
        reordered += int(best[1] and np.abs(c_phi - t_phi).max() > TOL)
    return worst, reordered


def _formation_context(groups: torch.Tensor, side: float = 0.5):
    from clae_formation import FormationContext

    return FormationContext(groups, side, torch.ones(1, len(groups)))


@torch.no_grad()
def _rollout(scenario: str, seed: int, random_actions: bool):
    """States [E = 2] of a simulator flown STEPS steps by the base policy or by random
    actions, every 3rd one (the first included)."""
    from clae_sdk.policies.checkpoint import SHIPPED_DIR, load_policy
    from clae_sdk.sim.core import Simulator

    policy = load_policy(SHIPPED_DIR)
    sim = Simulator(2, 8, scenario, noise=False, seed=seed)
    gen = torch.Generator().manual_seed(seed)
    states = []
    for t in range(STEPS):
        if t % 3 == 0:
            s = sim.state
            states.append(SimpleNamespace(pos=s.pos.clone(), vel=s.vel.clone(),
                                          goals=s.goals.clone()))
        actions = (2 * torch.rand(2, 8, 4, generator=gen) - 1 if random_actions
                   else policy(sim.obs))
        sim.step(actions)
    return sim.world, states


@pytest.mark.parametrize("random_actions", [False, True], ids=["base-policy", "random-actions"])
def test_formation_head_matches_torch_on_recorded_states(core, random_actions):
    from clae_formation import FormationBehavior

    behavior = FormationBehavior()
    world, states = _rollout("square_to_square", seed=5, random_actions=random_actions)
    context = _formation_context(world.groups)
    c, t, flags = [], [], []
    for state in states:
        torch_head = behavior.head(state, context)
        for e in range(state.pos.shape[0]):
            heads, f = c_heads(core, FORMATION, state.pos[e], state.vel[e], state.goals[e],
                               world.groups)
            c.append(heads)
            t.append(torch_head[e].numpy())
            flags.append(f)
    error, reordered = formation_error(np.concatenate(c), np.concatenate(t))
    print(f"\nformation head, {len(states)} states x 2 envs x 8 robots "
          f"({'random actions' if random_actions else 'base policy'}): max |C - torch| "
          f"{error:.3g}; heads with tied teammates in the other order: {reordered}")
    assert error < TOL
    assert not (np.concatenate(flags) & FEW_TEAMMATES).any()


def test_formation_head_matches_torch_on_random_states(core):
    from clae_formation import FormationBehavior

    behavior = FormationBehavior()
    gen = torch.Generator().manual_seed(0)
    c, t = [], []
    for trial in range(200):
        n = 8 if trial % 2 else 4  # the table holds CLAE_MAX_PEERS = 10 peers
        groups = torch.randperm(n, generator=gen) % (n // 4)  # shuffled groups of four
        pos = torch.rand(1, n, 3, generator=gen) * torch.tensor([8.0, 8.0, 3.0]) - 4.0
        if trial % 5 == 0:
            pos[..., :2] *= 0.05  # packed within 0.4 m
        state = SimpleNamespace(pos=pos, vel=torch.randn(1, n, 3, generator=gen),
                                goals=torch.rand(1, n, 3, generator=gen) * 6.0 - 3.0)
        side = float(0.2 + torch.rand(1, generator=gen))
        c.append(c_heads(core, FORMATION, state.pos[0], state.vel[0], state.goals[0], groups,
                         side)[0])
        t.append(behavior.head(state, _formation_context(groups, side))[0].numpy())
    error, reordered = formation_error(np.concatenate(c), np.concatenate(t))
    print(f"\nformation head, 200 random states: max |C - torch| {error:.3g}")
    assert error < TOL and reordered == 0


@torch.no_grad()
@pytest.mark.parametrize("random_actions", [False, True], ids=["base-policy", "random-actions"])
def test_stealth_head_matches_torch_on_recorded_states(core, random_actions):
    from clae_stealth import StealthBehavior

    behavior = StealthBehavior()
    world, states = _rollout("cameras", seed=6, random_actions=random_actions)
    c, t = [], []
    for state in states:
        state.cameras, state.camera_radius = world.cameras, world.camera_radius
        torch_head = behavior.head(state, None)
        for e in range(state.pos.shape[0]):
            cameras = world.cameras[e].numpy()
            assert core.set_cameras(cameras, len(cameras), world.camera_radius) == 0
            heads, flags = c_heads(core, CAMERA, state.pos[e], state.vel[e], state.goals[e])
            assert not (flags & (CAMERA_COUNT | CAMERA_INVALID)).any()
            c.append(heads)
            t.append(torch_head[e].numpy())
    c, t = np.concatenate(c), np.concatenate(t)
    error = float(np.abs(c.astype(np.float64) - t).max())
    inside = float((t[:, 9:] < 0).mean())
    print(f"\nstealth head, {len(states)} states x 2 envs x 8 robots "
          f"({'random actions' if random_actions else 'base policy'}): max |C - torch| "
          f"{error:.3g}; grid points inside a zone {inside:.2f}")
    assert error < TOL


@torch.no_grad()
def test_stealth_head_matches_torch_on_random_states(core):
    from clae_stealth import StealthBehavior

    behavior = StealthBehavior()
    gen = torch.Generator().manual_seed(1)
    c, t = [], []
    for trial in range(200):
        count = 1 + trial % MAX_CAMERAS
        angle = 2 * torch.pi * torch.rand(1, count, generator=gen)
        cameras = torch.cat([torch.rand(1, count, 2, generator=gen) * 8.0 - 4.0,
                             torch.cos(angle).unsqueeze(-1), torch.sin(angle).unsqueeze(-1)],
                            -1)
        radius = float(0.5 + 3.0 * torch.rand(1, generator=gen))
        state = SimpleNamespace(pos=torch.rand(1, 8, 3, generator=gen) * 10.0 - 5.0,
                                vel=torch.randn(1, 8, 3, generator=gen),
                                goals=torch.rand(1, 8, 3, generator=gen) * 6.0 - 3.0,
                                cameras=cameras, camera_radius=radius)
        assert core.set_cameras(cameras[0].numpy(), count, radius) == 0
        c.append(c_heads(core, CAMERA, state.pos[0], state.vel[0], state.goals[0])[0])
        t.append(behavior.head(state, None)[0].numpy())
    error = float(np.abs(np.concatenate(c).astype(np.float64) - np.concatenate(t)).max())
    print(f"\nstealth head, 200 random states (1-8 cameras): max |C - torch| {error:.3g}")
    assert error < TOL


def test_head_sizes_agree_between_the_exporter_the_sdk_and_the_core(core):
    for name, (_, size) in BEHAVIORS.items():
        assert get("behaviors", name).head_dim == size
        head, _ = core.head(behavior_id(name), 0, [0.0] * 3, [0.0] * 3, [0.0] * 3)
        assert len(head) == size
    assert max(size for _, size in BEHAVIORS.values()) <= LIMITS["CLAE_MAX_HEAD_DIM"]
    out = np.zeros(64, np.float32)
    flags = np.zeros(1, np.uint32)
    zero = np.zeros(3, np.float32)
    for unknown in (0, 4, 255):  # no head: -1
        assert core.lib.clae_host_head(unknown, 0, zero, zero, zero, zero, 0, out, flags) == -1


# --- formation: teammates from the neighbour table ---------------------------------------

SELF = {"pos": [0.0, 0.0, 1.0], "vel": [0.1, -0.2, 0.0], "goal": [2.0, 1.0, 1.5]}


def _formation_head(core, now_ms: int, group: int = 0, side: float = 0.5):
    core.set_formation(0, group, side)
    return core.head(FORMATION, 0, SELF["pos"], SELF["vel"], SELF["goal"], now_ms=now_ms)


def _phi(pos, vel) -> list[float]:
    dx, dy = pos[0] - SELF["pos"][0], pos[1] - SELF["pos"][1]
    return [float(np.float32(np.hypot(dx, dy))), dx, dy, vel[0] - SELF["vel"][0],
            vel[1] - SELF["vel"][1]]


def test_formation_head_layout_and_teammates_of_the_own_group_only(core):
    core.swarm_reset(1)
    peers = {  # id: (group, pos, vel)
        1: (0, [0.0, 0.6, 1.0], [0.0, 0.1, 0.0]),
        2: (1, [0.1, 0.0, 1.0], [0.0, 0.0, 0.0]),   # nearest, but of the other group
        3: (0, [0.5, 0.0, 3.0], [0.2, 0.0, 0.5]),   # xy distance: z does not count
        4: (0, [-0.7, -0.7, 1.0], [0.0, 0.0, 0.0]),
        5: (2, [0.0, 0.2, 1.0], [0.0, 0.0, 0.0]),
    }
    for j, (group, p, v) in peers.items():
        core.hear(0, j, p, v, now_ms=0, group=group)
    head, flags = _formation_head(core, now_ms=0, side=0.42)
    assert flags == 0
    np.testing.assert_allclose(head[:9], [0.1, -0.2, 0.0, 2.0, 1.0, 0.5, 0.0, 0.0, 1.0],
                               atol=1e-7)
    expected = _phi(*peers[3][1:]) + _phi(*peers[1][1:]) + _phi(*peers[4][1:])
    np.testing.assert_allclose(head[PHI], expected, atol=1e-6)
    assert head[24] == np.float32(0.42)
    other, _ = _formation_head(core, now_ms=0, group=1)  # group 1: only robot 2
    np.testing.assert_allclose(other[9:14], _phi(*peers[2][1:]), atol=1e-6)


@pytest.mark.parametrize("teammates", [0, 1, 2])
def test_fewer_than_three_teammates_give_zero_rows_and_a_flag(core, teammates):
    core.swarm_reset(1)
    core.hear(0, 9, [0.3, 0.0, 1.0], [0.0, 0.0, 0.0], now_ms=0, group=1)  # not a teammate
    placed = [[0.0, 0.8, 1.0], [0.4, 0.0, 1.0]][:teammates]
    for j, p in enumerate(placed):
        core.hear(0, j + 1, p, [0.0, 0.0, 0.0], now_ms=0, group=0)
    head, flags = _formation_head(core, now_ms=0)
    assert flags & FEW_TEAMMATES
    rows = head[PHI].reshape(3, 5)
    nearest = sorted(placed, key=lambda p: np.hypot(p[0], p[1]))
    for k, p in enumerate(nearest):
        np.testing.assert_allclose(rows[k], _phi(p, [0.0, 0.0, 0.0]), atol=1e-6)
    assert (rows[teammates:] == 0).all()
    assert np.isfinite(head).all() and head[24] == np.float32(0.5)


def test_stale_teammates_are_never_used(core):
    core.swarm_reset(1, timeout_ms=200)
    core.hear(0, 1, [0.2, 0.0, 1.0], [0.0, 0.0, 0.0], now_ms=1000, group=0)  # nearest, old
    core.hear(0, 2, [0.0, 0.5, 1.0], [0.0, 0.0, 0.0], now_ms=1150, group=0)
    core.hear(0, 3, [0.0, -0.9, 1.0], [0.0, 0.0, 0.0], now_ms=1150, group=0)
    fresh, flags = _formation_head(core, now_ms=1200)  # robot 1 is 200 ms old: still fresh
    assert flags == 0 and fresh[9] == np.float32(0.2)
    stale, flags = _formation_head(core, now_ms=1201)  # 201 ms: stale, skipped
    assert flags & FEW_TEAMMATES and flags & DROPPED
    rows = stale[PHI].reshape(3, 5)
    np.testing.assert_allclose(rows[0], _phi([0.0, 0.5], [0.0, 0.0]), atol=1e-6)
    np.testing.assert_allclose(rows[1], _phi([0.0, -0.9], [0.0, 0.0]), atol=1e-6)
    assert (rows[2] == 0).all()
    gone, flags = _formation_head(core, now_ms=5000)
    assert flags & FEW_TEAMMATES and (gone[PHI] == 0).all()
    core.hear(0, 1, [0.2, 0.0, 1.0], [0.0, 0.0, 0.0], now_ms=5000, group=0)  # heard again
    back, _ = _formation_head(core, now_ms=5000)
    assert back[9] == np.float32(0.2) and (back[14:24] == 0).all()


def test_a_peer_that_changes_group_moves_with_its_latest_broadcast(core):
    core.swarm_reset(1)
    core.hear(0, 1, [0.3, 0.0, 1.0], [0.0, 0.0, 0.0], now_ms=0, group=0)
    assert _formation_head(core, now_ms=0)[0][9] == np.float32(0.3)
    core.hear(0, 1, [0.3, 0.0, 1.0], [0.0, 0.0, 0.0], now_ms=10, group=1)
    head, flags = _formation_head(core, now_ms=10)
    assert flags & FEW_TEAMMATES and (head[PHI] == 0).all()


def test_tied_teammates_are_ordered_by_peer_id(core):
    """Exact ties in distance: the lower peer id first, whatever the order heard (torch.topk
    orders exact ties by its selection algorithm: formation_error accepts either order)."""
    core.swarm_reset(1)
    square = {7: [0.5, 0.0, 1.0], 2: [0.0, 0.5, 1.0], 5: [-0.5, 0.0, 1.0]}
    for j, p in square.items():
        core.hear(0, j, p, [0.0, 0.0, 0.0], now_ms=0, group=0)
    rows = _formation_head(core, now_ms=0)[0][PHI].reshape(3, 5)
    assert (rows[:, 0] == np.float32(0.5)).all()
    np.testing.assert_array_equal(rows[:, 1:3], [[0.0, 0.5], [-0.5, 0.0], [0.5, 0.0]])


# --- camera list ---------------------------------------------------------------------------

CAMERAS = np.array([[1.0, 0.0, 1.0, 0.0], [-2.0, 1.0, 0.0, -1.0], [0.5, 3.0, -0.6, -0.8]],
                   np.float32)
AT = {"pos": [1.2, 0.3, 1.0], "vel": [0.0, 0.0, 0.0], "goal": [0.0, 0.0, 1.0]}


def _camera_grid(core) -> tuple[np.ndarray, int]:
    head, flags = core.head(CAMERA, 0, AT["pos"], AT["vel"], AT["goal"])
    return head[9:], flags


def _sdk_grid(cameras: np.ndarray, radius: float) -> np.ndarray:
    from clae_stealth import zone_grid

    pos = torch.tensor([[AT["pos"]]], dtype=torch.float32)
    return zone_grid(pos, torch.as_tensor(cameras).reshape(1, -1, 4), radius)[0, 0].numpy()


def test_camera_head_layout(core):
    core.swarm_reset(1)
    assert core.set_cameras(CAMERAS, 3, 2.5) == 0
    head, flags = core.head(CAMERA, 0, AT["pos"], [0.3, 0.1, -0.2], AT["goal"])
    assert flags == 0
    np.testing.assert_allclose(head[:9], [1.2, 0.3, 1.0, 0.3, 0.1, -0.2, -1.2, -0.3, 0.0],
                               atol=1e-7)
    np.testing.assert_allclose(head[9:], _sdk_grid(CAMERAS, 2.5), atol=TOL)
    assert (head[9:] < 0).any()  # the first camera sees the robot


def test_no_cameras_read_the_empty_distance(core):
    core.swarm_reset(1)
    assert core.set_cameras(np.zeros((0, 4)), 0, 2.5) == 0
    grid, flags = _camera_grid(core)
    assert flags == 0 and (grid == CAMERA_EMPTY).all()


def test_negative_camera_count_stores_none(core):
    core.swarm_reset(1)
    assert core.set_cameras(CAMERAS, -2, 2.5) == CAMERA_COUNT
    grid, flags = _camera_grid(core)
    assert flags == 0 and (grid == CAMERA_EMPTY).all()  # nothing stored: a clean list


def test_too_many_cameras_keeps_the_first_8(core):
    gen = np.random.default_rng(0)
    angle = gen.uniform(0, 2 * np.pi, 12)
    rows = np.column_stack([gen.uniform(-4, 4, (12, 2)), np.cos(angle), np.sin(angle)])
    rows[10] = [1.2, 0.3, 1.0, 0.0]  # on the robot, beyond the limit
    core.swarm_reset(1)
    assert core.set_cameras(rows, 12, 2.0) == CAMERA_COUNT
    grid, flags = _camera_grid(core)
    assert flags == 0
    np.testing.assert_allclose(grid, _sdk_grid(rows[:MAX_CAMERAS].astype(np.float32), 2.0),
                               atol=TOL)


@pytest.mark.parametrize("count", [-1, MAX_CAMERAS + 1, 1_000_000])
def test_a_corrupted_camera_count_is_clamped_at_every_head(core, count):
    rows = np.tile(CAMERAS[:1], (MAX_CAMERAS, 1))
    core.swarm_reset(1)
    core.set_cameras(rows, count, 2.5, raw=True)
    grid, flags = _camera_grid(core)
    assert flags & CAMERA_COUNT
    expected = (np.full(9, CAMERA_EMPTY) if count < 0 else _sdk_grid(rows, 2.5))
    np.testing.assert_allclose(grid, expected, atol=TOL)


def test_non_finite_cameras_are_skipped(core):
    rows = CAMERAS.copy()
    rows[0, 2] = np.nan
    rows[2, 1] = np.inf
    core.swarm_reset(1)
    core.set_cameras(rows, 3, 2.5)
    grid, flags = _camera_grid(core)
    assert flags & CAMERA_INVALID and np.isfinite(grid).all()
    np.testing.assert_allclose(grid, _sdk_grid(CAMERAS[1:2], 2.5), atol=TOL)


def test_non_finite_camera_radius_ignores_every_camera(core):
    core.swarm_reset(1)
    core.set_cameras(CAMERAS, 3, np.inf)
    grid, flags = _camera_grid(core)
    assert flags & CAMERA_INVALID and (grid == CAMERA_EMPTY).all()


# --- through the full step -----------------------------------------------------------------

EYE = np.eye(3, dtype=np.float32).reshape(9)
FALLBACK = 0x20


def _step(core, now_ms: int = 0):
    return core.robot_step(0, [0.0, 0.0, 1.0], [0.1, 0.0, 0.0], EYE, [0.0] * 3,
                           [1.0, 1.0, 1.5], [0.0] * 3, now_ms)


def test_the_step_raises_the_head_flags_when_the_actor_runs(compile_bundle):
    formation = compile_bundle("random-formation-errpres").core  # the actor every 10 steps
    formation.swarm_reset(1)
    formation.hear(0, 3, [0.4, 0.0, 1.0], [0.0] * 3, now_ms=0, group=0)
    steps = [_step(formation, now_ms=10 * t) for t in range(11)]
    assert [s["steered"] for s in steps] == [1] + [0] * 9 + [1]
    assert [bool(s["flags"] & FEW_TEAMMATES) for s in steps] == [True] + [False] * 9 + [True]
    assert not any(s["flags"] & FALLBACK for s in steps)
    stealth = compile_bundle("random-stealth-multiplicative-gaussian").core  # every step
    stealth.swarm_reset(1)
    stealth.set_cameras(np.tile(CAMERAS[:1], (MAX_CAMERAS, 1)), 1_000_000, 2.5, raw=True)
    out = _step(stealth)
    assert out["steered"] and out["flags"] & CAMERA_COUNT and not out["flags"] & FALLBACK
    stealth.set_cameras(np.full((1, 4), np.nan), 1, 2.5)
    assert _step(stealth)["flags"] & CAMERA_INVALID


def test_a_non_finite_side_falls_back_to_the_unedited_base_policy(compile_bundle):
    core = compile_bundle("random-formation-tanh").core
    core.swarm_reset(1)
    core.set_formation(0, 0, np.nan)
    out = _step(core)
    assert out["steered"] and out["flags"] & FALLBACK
    assert np.array_equal(out["edited"], out["fused"])
