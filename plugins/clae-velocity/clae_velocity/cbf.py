"""A batched, decentralised single-integrator CBF safety filter for velocity references.

Every robot solves its own QP (``u`` its velocity, ``u_ref`` the nominal one)::

    min |u - u_ref|^2   s.t.   a_i^T u <= b_i  (cylinders, other robots),   lo <= u <= hi

Rows (``gamma`` in 1/s, ``h >= 0`` on the safe side):

* cylinder ``c``: ``h = |p_xy - c|^2 - (r + r_d)^2``, row ``-2 (p_xy - c)^T u_xy <= gamma_o h``;
* other robot ``j``: ``h = |p_i - p_j|^2 - D_s^2``, row ``-2 (p_i - p_j)^T u <= gamma_r h / 2``
  (robot ``i`` takes half of the pair constraint, robot ``j`` the other half);
* walls, floor and ceiling (``h = p_k - lo_k`` and ``hi_k - p_k`` with a margin) together with
  the per-axis speed bound give the box ``lo <= u <= hi``.

Inside a margin (``h < 0``) the right-hand side is floored at ``-v_escape |a|`` (leave at most
at ``v_escape``), so the QP stays feasible unless two constraints push in opposite
directions. Rows that no velocity in the box can violate are dropped exactly (they cannot be
active); of the others the ``max_rows`` tightest are kept.

Solver (vectorised over envs x robots, no per-robot Python loop):

1. Hildreth's dual coordinate ascent, generalised to the box: for multipliers ``lam >= 0``
   the box-constrained primal is ``u(lam) = clip(u_ref - A^T lam, lo, hi)``, and a sweep
   updates one multiplier at a time, ``lam_i <- max(0, lam_i + (a_i^T u(lam) - b_i) /
   |a_i|^2)`` (exact Hildreth while the box is inactive). A fixed number of sweeps
   (``sweeps``) gives a warm start and a guess of the active set.
2. Active-set polish, only for robots with an active constraint: project ``u_ref`` exactly
   onto the active rows held as equalities (float64), then drop the row with the most
   negative multiplier or add the most violated row; at most ``rounds`` rounds. A robot is
   *certified* once primal feasibility and ``lam >= 0`` hold to ``tol``: these are the KKT
   conditions of a convex QP, so its ``u`` is the exact optimum.
3. A robot not certified after ``rounds`` (rare; always when its QP is infeasible) gets its
   Hildreth iterate scaled toward 0 until every row with ``b >= 0`` holds: safe, if not
   optimal (0 is feasible whenever the robot is outside every margin).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from clae_sdk.sim.params import SimConfig

_EPS = 1e-9


@dataclass(frozen=True)
class CBFConfig:
    """Margins, gains and solver settings of the filter (SI units).

    ``robot_radius`` (r_d) is added to the cylinder radius: drone arm
    (:attr:`~clae_sdk.sim.params.CrazyflieParams.arm`, 0.046 m) plus 0.054 m of tracking
    margin, which leaves a 0.2 m wide corridor through the 0.4 m gaps. The room is the
    simulator's (:class:`~clae_sdk.sim.params.SimConfig`).
    """

    robot_radius: float = 0.1
    gamma_obstacle: float = 2.0
    safety_distance: float = 0.25
    gamma_robot: float = 2.0
    room_low: tuple[float, float, float] = SimConfig.room_low
    room_high: tuple[float, float, float] = SimConfig.room_high
    wall_margin: float = 0.3
    floor_margin: float = 0.5
    gamma_wall: float = 1.0
    max_speed_xy: float = 1.0
    max_speed_z: float = 0.6
    escape_speed: float = 0.5
    max_rows: int = 8
    sweeps: int = 4
    rounds: int = 12
    tol: float = 1e-5


@dataclass
class Constraints:
    """Per-robot QP data: rows ``A`` [..., m, 3], ``b`` [..., m]; box ``lo``, ``hi`` [..., 3].

    Unused rows have ``A = 0`` and ``b = 1``.
    """

    a: torch.Tensor
    b: torch.Tensor
    lo: torch.Tensor
    hi: torch.Tensor

    def as_rows(self) -> tuple[torch.Tensor, torch.Tensor]:
        """Every constraint as rows ``a^T u <= b``: the general rows, ``u_k <= hi_k``, then
        ``-u_k <= -lo_k`` (``A`` [..., m + 6, 3], ``b`` [..., m + 6])."""
        eye = torch.eye(3, dtype=self.a.dtype, device=self.a.device)
        eye = eye.expand(*self.lo.shape[:-1], 3, 3)
        return (torch.cat([self.a, eye, -eye], -2),
                torch.cat([self.b, self.hi, -self.lo], -1))

    def violation(self, u: torch.Tensor) -> torch.Tensor:
        """[...] largest constraint violation of ``u`` (0 when feasible)."""
        rows = (self.a * u.unsqueeze(-2)).sum(-1) - self.b
        box = torch.cat([u - self.hi, self.lo - u, rows], -1)
        return box.amax(-1).clamp_min(0.0)


def velocity_box(pos: torch.Tensor, cfg: CBFConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """``(lo, hi)`` [..., 3]: the wall, floor and ceiling rows merged with the speed bound."""
    margin = pos.new_tensor([cfg.wall_margin, cfg.wall_margin, cfg.floor_margin])
    low = pos.new_tensor(cfg.room_low) + margin
    high = pos.new_tensor(cfg.room_high) - margin
    speed = pos.new_tensor([cfg.max_speed_xy, cfg.max_speed_xy, cfg.max_speed_z])
    hi = torch.minimum(speed, cfg.gamma_wall * (high - pos)).clamp_min(-cfg.escape_speed)
    lo = torch.maximum(-speed, -cfg.gamma_wall * (pos - low)).clamp_max(cfg.escape_speed)
    return lo, torch.maximum(hi, lo)


def obstacle_rows(pos: torch.Tensor, obstacles: torch.Tensor, radius: float,
                  cfg: CBFConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """Cylinder rows: ``A`` [E, N, O, 3], ``b`` [E, N, O] for ``pos`` [E, N, 3]."""
    rel = pos[..., None, :2] - obstacles[:, None, :, :]  # [E, N, O, 2]
    h = (rel * rel).sum(-1) - (radius + cfg.robot_radius) ** 2
    a = torch.cat([-2.0 * rel, torch.zeros_like(rel[..., :1])], -1)
    return a, _floored(cfg.gamma_obstacle * h, a, cfg)


def robot_rows(pos: torch.Tensor, cfg: CBFConfig) -> tuple[torch.Tensor, torch.Tensor]:
    """Rows against the other robots: ``A`` [E, N, N, 3], ``b`` [E, N, N] (self row unused)."""
    rel = pos[..., :, None, :] - pos[..., None, :, :]  # [E, N, N, 3]: p_i - p_j
    h = (rel * rel).sum(-1) - cfg.safety_distance ** 2
    a = -2.0 * rel
    b = _floored(0.5 * cfg.gamma_robot * h, a, cfg)
    unused = (a * a).sum(-1) < _EPS  # self, or two robots at the same point
    return a.masked_fill(unused[..., None], 0.0), b.masked_fill(unused, 1.0)


def _floored(b: torch.Tensor, a: torch.Tensor, cfg: CBFConfig) -> torch.Tensor:
    return torch.maximum(b, -cfg.escape_speed * a.norm(dim=-1))


def constraints(pos: torch.Tensor, obstacles: torch.Tensor, radius: float,
                cfg: CBFConfig = CBFConfig(), max_rows: int | None = None) -> Constraints:
    """All constraints of every robot (``pos`` [E, N, 3], ``obstacles`` [E, O, 2]).

    With ``max_rows`` (default ``cfg.max_rows``; 0 keeps every row) only the rows that some
    velocity in the box violates are kept, the tightest first.
    """
    lo, hi = velocity_box(pos, cfg)
    a_o, b_o = obstacle_rows(pos, obstacles, radius, cfg)
    a_r, b_r = robot_rows(pos, cfg)
    a, b = torch.cat([a_o, a_r], -2), torch.cat([b_o, b_r], -1)
    keep = cfg.max_rows if max_rows is None else max_rows
    if keep:
        a, b = tightest_rows(a, b, lo, hi, keep)
    return Constraints(a, b, lo, hi)


def tightest_rows(a: torch.Tensor, b: torch.Tensor, lo: torch.Tensor, hi: torch.Tensor,
                  k: int) -> tuple[torch.Tensor, torch.Tensor]:
    """At most ``k`` rows with the smallest slack ``(b - max_box a^T u) / |a|``: rows with
    positive slack are implied by the box, cannot be active and are dropped (unused where
    another robot of the batch still needs that many rows)."""
    worst = torch.maximum(a * hi.unsqueeze(-2), a * lo.unsqueeze(-2)).sum(-1)
    slack = (b - worst) / a.norm(dim=-1).clamp_min(_EPS)
    k = min(k, b.shape[-1])
    slack, idx = torch.topk(slack, k, dim=-1, largest=False)
    a = a.gather(-2, idx.unsqueeze(-1).expand(*idx.shape, a.shape[-1]))
    b = b.gather(-1, idx)
    implied = slack > 0
    used = int((~implied).sum(-1).amax()) if implied.numel() else 0  # sorted: tightest first
    a, b, implied = a[..., :used, :], b[..., :used], implied[..., :used]
    return a.masked_fill(implied[..., None], 0.0), b.masked_fill(implied, 1.0)


@dataclass
class Solution:
    """QP solution: ``u`` [..., 3]; ``lam`` [..., m + 6] multipliers of the rows of
    :meth:`Constraints.as_rows` (general rows, then ``u <= hi``, then ``-u <= -lo``);
    ``certified`` [...] whether ``(u, lam)`` passed the KKT check (then ``u`` is the exact
    optimum to ``tol``)."""

    u: torch.Tensor
    lam: torch.Tensor
    certified: torch.Tensor


def hildreth(u_ref: torch.Tensor, c: Constraints, sweeps: int
             ) -> tuple[torch.Tensor, torch.Tensor]:
    """``(w, lam)`` after ``sweeps`` of box-aware Hildreth; the iterate is ``clip(w, lo, hi)``."""
    a, b = c.a, c.b
    norm2 = (a * a).sum(-1)
    inv = torch.where(norm2 > _EPS, 1.0 / norm2.clamp_min(_EPS), torch.zeros_like(norm2))
    lam = torch.zeros_like(b)
    w = u_ref.clone()  # u_ref - A^T lam
    for _ in range(sweeps):
        for i in range(b.shape[-1]):
            a_i = a[..., i, :]
            u = torch.minimum(torch.maximum(w, c.lo), c.hi)
            new = (lam[..., i] + ((a_i * u).sum(-1) - b[..., i]) * inv[..., i]).clamp_min(0.0)
            w = w - (new - lam[..., i]).unsqueeze(-1) * a_i
            lam[..., i] = new
    return w, lam


def _projection(u_ref: torch.Tensor, a: torch.Tensor, b: torch.Tensor, active: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
    """Closest point to ``u_ref`` with the ``active`` rows held as equalities, and the
    multipliers (0 on inactive rows)."""
    g = a * active.unsqueeze(-1)
    gram = g @ g.transpose(-1, -2)
    diag = torch.where(active, 1e-10, 1.0)
    gram = gram + torch.diag_embed(diag)
    rhs = ((g * u_ref.unsqueeze(-2)).sum(-1) - b) * active
    mu = torch.linalg.solve(gram, rhs.unsqueeze(-1)).squeeze(-1)
    return u_ref - (g * mu.unsqueeze(-1)).sum(-2), mu


def polish(u_ref: torch.Tensor, a: torch.Tensor, b: torch.Tensor, active: torch.Tensor,
           rounds: int, tol: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Active-set rounds from a guessed ``active`` set: project exactly (float64), then drop
    the most negative multiplier or add the most violated row; ``(u, lam, certified)``."""
    u_ref, a, b = u_ref.double(), a.double(), b.double()
    norm = a.norm(dim=-1).clamp_min(_EPS)
    u, lam = u_ref.clone(), torch.zeros_like(b)
    done = torch.zeros(active.shape[:-1], dtype=torch.bool, device=a.device)
    pending = torch.arange(len(done), device=a.device)
    active = active.clone()
    for _ in range(rounds):
        if pending.numel() == 0:
            break
        a_p, b_p, act = a[pending], b[pending], active[pending]
        cand, mu = _projection(u_ref[pending], a_p, b_p, act)
        viol = ((a_p * cand.unsqueeze(-2)).sum(-1) - b_p) / norm[pending]
        ok = (viol.amax(-1) <= tol) & (mu.amin(-1) >= -tol)
        u[pending[ok]], lam[pending[ok]] = cand[ok], mu[ok]
        done[pending[ok]] = True
        negative = mu.amin(-1) < -tol
        drop = torch.nn.functional.one_hot(mu.argmin(-1), b.shape[-1]).bool()
        add = torch.nn.functional.one_hot(viol.argmax(-1), b.shape[-1]).bool()
        active[pending] = act ^ torch.where(negative[..., None], drop, add)
        pending = pending[~ok]
    return u, lam.clamp_min(0.0), done


def toward_zero(u: torch.Tensor, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """``s u`` with the largest ``s`` in [0, 1] that satisfies every row with ``b >= 0``
    (the box holds ``0`` and ``u``): a safe, if not optimal, fallback."""
    au = (a * u.unsqueeze(-2)).sum(-1)
    limit = torch.where((au > b) & (b >= 0), b / au.clamp_min(_EPS), torch.ones_like(b))
    limit = torch.cat([limit, torch.ones_like(u[..., :1])], -1)  # also when there are no rows
    return u * limit.amin(-1, keepdim=True).clamp(0.0, 1.0)


def solve(u_ref: torch.Tensor, c: Constraints, sweeps: int = 4, rounds: int = 12,
          tol: float = 1e-5) -> Solution:
    """Solve every robot's QP: Hildreth sweeps, then an exact active-set polish where any
    constraint is active. A robot whose polish is not certified gets its Hildreth iterate
    scaled toward 0 until it satisfies every row whose ``b >= 0`` (:func:`toward_zero`)."""
    w, lam_rows = hildreth(u_ref, c, sweeps)
    u = torch.minimum(torch.maximum(w, c.lo), c.hi)
    a, b = c.as_rows()
    active = torch.cat([lam_rows > 0, w > c.hi, w < c.lo], -1)
    lam = torch.zeros_like(b)
    certified = ~active.any(-1) & (c.violation(u_ref) <= tol)  # u_ref itself is safe
    todo = ~certified
    if bool(todo.any()):
        pu, plam, pok = polish(u_ref[todo], a[todo], b[todo], active[todo], rounds, tol)
        fallback = toward_zero(u[todo], c.a[todo], c.b[todo])
        u = u.clone()
        u[todo] = torch.where(pok[..., None], pu.to(u.dtype), fallback)
        lam[todo] = plam.to(lam.dtype)
        certified = certified.clone()
        certified[todo] = pok
    return Solution(u, lam, certified)


def safety_filter(u_ref: torch.Tensor, pos: torch.Tensor, obstacles: torch.Tensor,
                  radius: float, cfg: CBFConfig = CBFConfig()) -> torch.Tensor:
    """[E, N, 3] safe velocities closest to ``u_ref`` (every robot filters its own)."""
    c = constraints(pos, obstacles, radius, cfg)
    return solve(u_ref, c, cfg.sweeps, cfg.rounds, cfg.tol).u
