"""Closed-form minimum-snap trajectories (Richter, Bry & Roy 2013), batched over trajectories.

Each of the ``M`` segments is a 7th-order polynomial per axis in normalised time
``tau = (t - t_i) / T_i`` in [0, 1]. Position, velocity, acceleration and jerk are shared at
the knots; the waypoint positions and the zero start/end derivatives are fixed, the
interior velocity, acceleration and jerk are free and chosen to minimise the snap cost
``J = sum_i int_0^{T_i} |p''''(t)|^2 dt``.

With ``d_i`` the 8 endpoint derivatives of segment ``i`` (physical units), the segment cost is
``d_i^T H_i d_i`` with ``H_i = T_i^-7 S_i K S_i``, ``S_i = diag(T_i^j)`` and the constant
``K = A^-T Q A^-1`` of the unit segment (``A`` maps coefficients to endpoint derivatives,
``Q`` is the unit snap Gram matrix). Summing over segments on the stacked knot derivatives
gives ``R`` (= ``C^T M^T A^-T Q A^-1 M C`` in Bry/Roy notation), and the optimum is
``d_P = -R_PP^-1 R_PF d_F``. Derivatives are further scaled by the mean segment duration so
that ``R`` is dimensionless and well conditioned; all solving is in float64.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

COEFFS = 8  # coefficients per segment and axis (degree 7)
SHARED = 4  # derivatives 0..3 continuous at the knots
SNAP = 4  # the minimised derivative


def _falling(k: int, j: int) -> float:
    """``k! / (k - j)!`` (0 when ``j > k``)."""
    return float(math.perm(k, j)) if j <= k else 0.0


def unit_maps(dtype: torch.dtype = torch.float64) -> tuple[torch.Tensor, torch.Tensor]:
    """``(A, Q)`` of the unit segment: ``A @ c`` = derivatives 0..3 at tau = 0 then tau = 1;
    ``c^T Q c`` = ``int_0^1 (d^4 p / d tau^4)^2 d tau``."""
    a = torch.zeros(COEFFS, COEFFS, dtype=torch.float64)
    for j in range(SHARED):
        a[j, j] = math.factorial(j)
        for k in range(j, COEFFS):
            a[SHARED + j, k] = _falling(k, j)
    q = torch.zeros(COEFFS, COEFFS, dtype=torch.float64)
    for k in range(SNAP, COEFFS):
        for m in range(SNAP, COEFFS):
            q[k, m] = _falling(k, SNAP) * _falling(m, SNAP) / (k + m - 2 * SNAP + 1)
    return a.to(dtype), q.to(dtype)


_A, _Q = unit_maps()
_A_INV = torch.linalg.inv(_A)
_K = _A_INV.T @ _Q @ _A_INV
_ORDERS = torch.tensor([j for _ in range(2) for j in range(SHARED)], dtype=torch.float64)


@dataclass
class MinSnapTrajectory:
    """A batch of piecewise-polynomial trajectories (leading batch shape ``...``).

    ``coeffs`` [..., M, 8, D]: ascending coefficients in the normalised time of each segment;
    ``knot_times`` [..., M + 1] s, starting at 0; ``end`` [..., D] the final waypoint.
    """

    coeffs: torch.Tensor
    knot_times: torch.Tensor
    end: torch.Tensor

    @property
    def num_segments(self) -> int:
        return self.coeffs.shape[-3]

    @property
    def durations(self) -> torch.Tensor:
        """[..., M] segment durations (s)."""
        return self.knot_times[..., 1:] - self.knot_times[..., :-1]

    @property
    def end_time(self) -> torch.Tensor:
        """[...] time at which the trajectory reaches its final waypoint (s)."""
        return self.knot_times[..., -1]

    def derivative(self, t: torch.Tensor, order: int = 0) -> torch.Tensor:
        """``order``-th time derivative [..., D] at times ``t`` (broadcastable to ``...``).

        ``t`` is clamped to [0, end_time]; at and after the end the position is the final
        waypoint and every derivative is 0.
        """
        return self.derivatives(t, (order,))[0]

    def derivatives(self, t: torch.Tensor, orders: tuple[int, ...]) -> list[torch.Tensor]:
        """:meth:`derivative` for each of ``orders``, locating the segments once."""
        shape = self.knot_times.shape[:-1]
        t = torch.as_tensor(t, dtype=self.knot_times.dtype, device=self.knot_times.device)
        t = t.expand(shape)
        after = (t >= self.end_time).unsqueeze(-1)
        t = torch.minimum(t.clamp_min(0.0), self.end_time)
        interior = self.knot_times[..., 1:-1]
        seg = (t.unsqueeze(-1) >= interior).sum(-1, keepdim=True)  # [..., 1]
        start = self.knot_times.gather(-1, seg).squeeze(-1)
        dur = self.durations.gather(-1, seg).squeeze(-1)
        index = seg[..., None, None].expand(*shape, 1, COEFFS, self.coeffs.shape[-1])
        c = self.coeffs.gather(-3, index).squeeze(-3)  # [..., 8, D]
        tau = ((t - start) / dur).unsqueeze(-1)
        out = []
        for order in orders:
            value = torch.zeros_like(c[..., 0, :])
            for k in range(COEFFS - 1, order - 1, -1):  # Horner on the differentiated polynomial
                value = value * tau + _falling(k, order) * c[..., k, :]
            value = value / dur.unsqueeze(-1) ** order
            final = self.end.to(value.dtype) if order == 0 else torch.zeros_like(value)
            out.append(torch.where(after, final, value))
        return out

    def position(self, t: torch.Tensor) -> torch.Tensor:
        """[..., D] positions at ``t``."""
        return self.derivative(t, 0)

    def velocity(self, t: torch.Tensor) -> torch.Tensor:
        """[..., D] velocities at ``t``."""
        return self.derivative(t, 1)

    def sample(self, per_segment: int) -> torch.Tensor:
        """[..., M * per_segment, D] positions at ``per_segment`` evenly spaced normalised
        times ``tau`` in [0, 1) of every segment (no segment search: cheap for many)."""
        tau = torch.arange(per_segment, dtype=self.coeffs.dtype,
                           device=self.coeffs.device) / per_segment
        powers = tau[:, None] ** torch.arange(COEFFS, device=tau.device)  # [S, 8]
        points = torch.einsum("sk,...mkd->...msd", powers, self.coeffs)
        return points.flatten(-3, -2)

    def snap_cost(self) -> torch.Tensor:
        """[...] ``sum_i int |p''''|^2 dt`` summed over axes (float64)."""
        c = self.coeffs.double()
        q = _Q.to(c.device)
        per_seg = torch.einsum("...kd,kl,...ld->...", c, q, c)
        return (per_seg * self.durations.double() ** -(2 * SNAP - 1)).sum(-1)

    def map(self, fn, *others: MinSnapTrajectory) -> MinSnapTrajectory:
        """Apply ``fn`` to every tensor, with the same tensor of each of ``others`` as further
        arguments (indexing, ``.to(device)``, scatter, stacking candidates)."""
        return MinSnapTrajectory(*(fn(*parts) for parts in zip(
            *((t.coeffs, t.knot_times, t.end) for t in (self, *others)), strict=True)))


def cost_matrix(durations: torch.Tensor) -> torch.Tensor:
    """[..., 4(M+1), 4(M+1)] scaled snap Hessian ``R`` on the stacked knot derivatives.

    Derivative ``j`` at the knots is expressed in units of ``s^j`` with ``s`` the mean
    segment duration (``d~_j = s^j d_j``), and the cost is multiplied by ``s^7``.
    """
    durations = durations.double()
    m = durations.shape[-1]
    ratio = durations / durations.mean(-1, keepdim=True)  # [..., M]
    powers = _ORDERS.to(ratio.device)
    exponent = powers[:, None] + powers[None, :] - (2 * SNAP - 1)  # [8, 8]
    h = _K.to(ratio.device) * ratio[..., None, None] ** exponent  # [..., M, 8, 8]
    size = SHARED * (m + 1)
    r = torch.zeros(*durations.shape[:-1], size, size, dtype=torch.float64, device=ratio.device)
    for i in range(m):
        block = slice(SHARED * i, SHARED * i + COEFFS)
        r[..., block, block] += h[..., i, :, :]
    return r


def _split(m: int) -> tuple[list[int], list[int]]:
    """Indices of the fixed (F) and free (P) knot derivatives for ``m`` segments."""
    fixed, free = [], []
    for knot in range(m + 1):
        for j in range(SHARED):
            end = knot in (0, m)
            (fixed if end or j == 0 else free).append(SHARED * knot + j)
    return fixed, free


def knot_derivatives(waypoints: torch.Tensor, durations: torch.Tensor) -> torch.Tensor:
    """[..., M+1, 4, D] optimal derivatives 0..3 at every knot (physical units, float64)."""
    wp = waypoints.double()
    m = durations.shape[-1]
    if wp.shape[-2] != m + 1:
        raise ValueError(f"{wp.shape[-2]} waypoints need {wp.shape[-2] - 1} durations, got {m}")
    batch, dim = wp.shape[:-2], wp.shape[-1]
    d = torch.zeros(*batch, m + 1, SHARED, dim, dtype=torch.float64, device=wp.device)
    d[..., :, 0, :] = wp
    flat = d.reshape(*batch, SHARED * (m + 1), dim)
    fixed, free = _split(m)
    if free:
        r = cost_matrix(durations)
        r_pp = r[..., free, :][..., :, free]
        r_pf = r[..., free, :][..., :, fixed]
        flat = flat.clone()
        flat[..., free, :] = -torch.linalg.solve(r_pp, r_pf @ flat[..., fixed, :])
    scale = durations.double().mean(-1)[..., None, None, None]  # undo d~_j = s^j d_j
    orders = torch.arange(SHARED, dtype=torch.float64, device=wp.device)[:, None]
    return flat.reshape(d.shape) / scale ** orders


def from_knots(knots: torch.Tensor, durations: torch.Tensor,
               dtype: torch.dtype | None = None) -> MinSnapTrajectory:
    """The trajectory with the given knot derivatives [..., M+1, 4, D] and durations [..., M]."""
    dur = durations.double()
    m = dur.shape[-1]
    ends = torch.stack([torch.cat([knots[..., i, :, :], knots[..., i + 1, :, :]], -2)
                        for i in range(m)], dim=-3).double()  # [..., M, 8, D]
    scale = dur[..., None] ** _ORDERS.to(dur.device)  # tau-derivatives: T^j d_j
    coeffs = _A_INV.to(dur.device) @ (ends * scale[..., None])
    times = torch.cat([torch.zeros_like(dur[..., :1]), dur.cumsum(-1)], -1)
    out = dtype or durations.dtype
    return MinSnapTrajectory(coeffs.to(out), times.to(out), knots[..., -1, 0, :].to(out))


def minimum_snap(waypoints: torch.Tensor, durations: torch.Tensor) -> MinSnapTrajectory:
    """Minimum-snap trajectories through ``waypoints`` [..., M+1, D] with ``durations``
    [..., M] (s, > 0), at rest (zero velocity, acceleration, jerk) at both ends."""
    if (durations <= 0).any():
        raise ValueError("segment durations must be positive")
    return from_knots(knot_derivatives(waypoints, durations), durations, waypoints.dtype)
