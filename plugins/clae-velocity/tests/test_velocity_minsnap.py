"""Minimum-snap closed form: waypoints, continuity, boundary conditions, optimality."""

import math

import pytest
import torch
from clae_velocity.minsnap import _split, from_knots, knot_derivatives, minimum_snap, unit_maps


def _problem(seed=0, batch=(3, 2), segments=4):
    g = torch.Generator().manual_seed(seed)
    wp = torch.randn(*batch, segments + 1, 3, generator=g, dtype=torch.float64)
    dur = 0.5 + 2.0 * torch.rand(*batch, segments, generator=g, dtype=torch.float64)
    return wp, dur


def _segment_derivative(traj, order, tau):
    """[..., M, D] derivative ``order`` of every segment at normalised time ``tau``."""
    c, dur = traj.coeffs, traj.durations
    value = sum(math.perm(k, order) * c[..., k, :] * tau ** (k - order) for k in range(order, 8))
    return value / dur[..., None] ** order


def test_unit_maps_match_definitions():
    a, q = unit_maps()
    c = torch.randn(8, dtype=torch.float64)
    assert torch.allclose(a[:4] @ c, torch.stack([math.factorial(j) * c[j] for j in range(4)]))
    grid = torch.linspace(0, 1, 20001, dtype=torch.float64)
    snap = sum(math.perm(k, 4) * c[k] * grid ** (k - 4) for k in range(4, 8))
    assert float(c @ q @ c) == pytest.approx(float(torch.trapezoid(snap**2, grid)), rel=1e-6)


def test_waypoints_are_hit_exactly():
    wp, dur = _problem()
    traj = minimum_snap(wp, dur)
    at_knots = torch.stack([traj.position(traj.knot_times[..., k]) for k in range(5)], -2)
    assert torch.allclose(at_knots, wp, atol=1e-10)
    assert torch.allclose(traj.knot_times[..., 1:] - traj.knot_times[..., :-1], dur)


def test_derivatives_0_to_3_continuous_and_4_to_6_by_optimality():
    wp, dur = _problem(1)
    traj = minimum_snap(wp, dur)
    for order in range(7):  # 0..3 by construction, 4..6 are the optimality conditions
        left = _segment_derivative(traj, order, 1.0)[..., :-1, :]
        right = _segment_derivative(traj, order, 0.0)[..., 1:, :]
        assert torch.allclose(left, right, atol=1e-6 * (1 + left.abs().max())), order
    left = _segment_derivative(traj, 7, 1.0)[..., :-1, :]
    right = _segment_derivative(traj, 7, 0.0)[..., 1:, :]
    assert (left - right).abs().max() > 1e-3  # the 7th derivative is free to jump


def test_start_and_end_at_rest():
    wp, dur = _problem(2)
    traj = minimum_snap(wp, dur)
    zero = torch.zeros((), dtype=torch.float64)
    for order in (1, 2, 3):
        assert torch.allclose(_segment_derivative(traj, order, 0.0)[..., 0, :], zero, atol=1e-10)
        assert torch.allclose(_segment_derivative(traj, order, 1.0)[..., -1, :], zero, atol=1e-8)
        assert torch.allclose(traj.derivative(zero, order), zero, atol=1e-10)


def test_clamped_outside_the_time_range():
    wp, dur = _problem(3)
    traj = minimum_snap(wp, dur)
    late = traj.end_time + 5.0
    assert torch.equal(traj.position(late), wp[..., -1, :])
    assert torch.equal(traj.velocity(late), torch.zeros_like(wp[..., -1, :]))
    assert torch.allclose(traj.position(torch.full((), -1.0)), wp[..., 0, :])
    assert torch.equal(traj.velocity(torch.full((), -1.0)), torch.zeros_like(wp[..., 0, :]))


def test_velocity_is_the_time_derivative_of_position():
    wp, dur = _problem(4)
    traj = minimum_snap(wp, dur)
    t = traj.end_time * torch.rand(traj.end_time.shape, dtype=torch.float64)
    h = 1e-6
    fd = (traj.position(t + h) - traj.position(t - h)) / (2 * h)
    assert torch.allclose(traj.velocity(t), fd, atol=1e-5)


def test_batched_equals_one_by_one():
    wp, dur = _problem(5)
    traj = minimum_snap(wp, dur)
    t = traj.end_time * 0.4
    single = minimum_snap(wp[1, 0], dur[1, 0])
    assert torch.allclose(traj.position(t)[1, 0], single.position(t[1, 0]), atol=1e-12)
    assert torch.allclose(traj.coeffs[1, 0], single.coeffs, atol=1e-10)


def test_perturbing_the_free_knot_derivatives_increases_the_cost():
    wp, dur = _problem(6, batch=(8,), segments=3)
    knots = knot_derivatives(wp, dur)
    best = from_knots(knots, dur).snap_cost()
    _, free = _split(3)
    g = torch.Generator().manual_seed(7)
    for _ in range(5):
        flat = knots.reshape(8, 16, 3).clone()
        flat[:, free] += 0.05 * torch.randn(8, len(free), 3, generator=g, dtype=torch.float64)
        other = from_knots(flat.reshape(knots.shape), dur)
        assert (other.snap_cost() > best).all()
        at_knots = torch.stack([other.position(other.knot_times[..., k]) for k in range(4)], -2)
        assert torch.allclose(at_knots, wp, atol=1e-10)  # still feasible


def _generic_qp(wp, dur):
    """Min snap as an equality-constrained QP on physical-time monomial coefficients (KKT)."""
    m, dim = len(dur), wp.shape[-1]
    n = 8 * m
    q = torch.zeros(n, n, dtype=torch.float64)
    for i, t_i in enumerate(dur.tolist()):
        for k in range(4, 8):
            for l_ in range(4, 8):
                q[8 * i + k, 8 * i + l_] = (math.perm(k, 4) * math.perm(l_, 4)
                                           * t_i ** (k + l_ - 7) / (k + l_ - 7))

    def row(i, t, order):
        r = torch.zeros(n, dtype=torch.float64)
        for k in range(order, 8):
            r[8 * i + k] = math.perm(k, order) * t ** (k - order)
        return r

    rows, rhs = [], []
    for i, t_i in enumerate(dur.tolist()):
        rows += [row(i, 0.0, 0), row(i, t_i, 0)]
        rhs += [wp[i], wp[i + 1]]
    zero = torch.zeros(dim, dtype=torch.float64)
    for order in (1, 2, 3):
        rows += [row(0, 0.0, order), row(m - 1, float(dur[-1]), order)]
        rhs += [zero, zero]
        for i in range(m - 1):
            rows.append(row(i, float(dur[i]), order) - row(i + 1, 0.0, order))
            rhs.append(zero)
    a, b = torch.stack(rows), torch.stack(rhs)
    kkt = torch.zeros(n + len(a), n + len(a), dtype=torch.float64)
    kkt[:n, :n], kkt[:n, n:], kkt[n:, :n] = 2 * q, a.T, a
    sol = torch.linalg.solve(kkt, torch.cat([torch.zeros(n, dim, dtype=torch.float64), b]))
    coeffs = sol[:n].reshape(m, 8, dim)
    cost = sum(float(coeffs[:, :, d].reshape(-1) @ q @ coeffs[:, :, d].reshape(-1))
               for d in range(dim))
    return coeffs, cost


def test_matches_a_generic_equality_constrained_qp():
    g = torch.Generator().manual_seed(8)
    wp = torch.randn(4, 3, generator=g, dtype=torch.float64)
    dur = torch.tensor([0.8, 1.3, 1.0], dtype=torch.float64)
    traj = minimum_snap(wp, dur)
    coeffs, cost = _generic_qp(wp, dur)
    assert float(traj.snap_cost()) == pytest.approx(cost, rel=1e-8)
    for t in torch.linspace(0, float(dur.sum()) - 1e-9, 37, dtype=torch.float64):
        i = int((t >= traj.knot_times[1:-1]).sum())
        local = t - traj.knot_times[i]
        expected = sum(coeffs[i, k] * local**k for k in range(8))
        assert torch.allclose(traj.position(t), expected, atol=1e-8)


def test_rejects_bad_shapes_and_durations():
    wp, dur = _problem(9)
    with pytest.raises(ValueError):
        minimum_snap(wp, -dur)
    with pytest.raises(ValueError):
        minimum_snap(wp[..., :3, :], dur)


def test_single_segment_is_the_rest_to_rest_polynomial():
    wp = torch.tensor([[0.0], [1.0]], dtype=torch.float64)
    traj = minimum_snap(wp, torch.tensor([2.0], dtype=torch.float64))
    tau = 0.3
    s = 35 * tau**4 - 84 * tau**5 + 70 * tau**6 - 20 * tau**7
    assert float(traj.position(torch.tensor(0.6, dtype=torch.float64))) == pytest.approx(s)


def test_sample_matches_evaluation_at_the_same_times():
    wp, dur = _problem(10)
    traj = minimum_snap(wp, dur)
    points = traj.sample(4)  # tau = 0, 0.25, 0.5, 0.75 of each of the 4 segments
    t = traj.knot_times[..., :-1, None] + dur[..., :, None] * torch.arange(4) / 4
    expected = torch.stack([traj.position(t[..., i, j]) for i in range(4) for j in range(4)], -2)
    assert torch.allclose(points, expected, atol=1e-10)
