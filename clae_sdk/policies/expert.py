"""A reactive expert pilot that flies from the 40-value observation alone.

The base policy is trained to imitate it (``clae base train``), so the expert sees
exactly what the network sees: ``p - g``, ``v``, ``R``, body ``omega``, ``z``, the two
nearest neighbors' relative state and the 3 x 3 obstacle SDF. It is a velocity field
(saturated goal attraction, a sideways nudge around close neighbors, circulation around
cylinders from the SDF gradient, a speed limit near cylinders, then the neighbor barrier
and last the cylinder barrier, so nothing pushes a robot into a cylinder, and a floor
guard) tracked by a cascaded controller (velocity -> thrust
direction -> body rates -> motor thrusts through the exact motor mixer).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from clae_sdk.sim.observations import SDF_CENTER
from clae_sdk.sim.params import CrazyflieParams


@dataclass(frozen=True)
class ExpertConfig:
    """Gains and limits of the expert (SI units)."""

    goal_gain: float = 1.2
    max_speed: float = 1.0
    obstacle_influence: float = 0.45  # m from the cylinder surface where avoidance starts
    obstacle_stop: float = 0.17  # m from the surface where no approach is allowed
    obstacle_push: float = 1.0  # 1/s: allowed approach speed per metre of clearance
    near_speed: float = 0.5  # m/s: speed limit at the stop distance (max_speed outside)
    neighbor_influence: float = 0.45  # m between centres where the sideways nudge starts
    neighbor_stop: float = 0.3  # m between centres where no approach is allowed
    neighbor_push: float = 1.0  # 1/s, as obstacle_push
    min_height: float = 0.5
    vel_gain: float = 4.0
    max_acc_xy: float = 4.0
    max_acc_z: float = 4.0
    max_tilt: float = 0.6  # rad
    att_gain: float = 12.0
    rate_gain: float = 30.0


def _normalize(v: torch.Tensor, eps: float = 1e-6) -> torch.Tensor:
    return v / v.norm(dim=-1, keepdim=True).clamp_min(eps)


class ExpertPilot(nn.Module):
    """``actions = expert(obs)`` for observations of any leading shape (``... x 40``)."""

    def __init__(self, cfg: ExpertConfig = ExpertConfig(), params: CrazyflieParams | None = None):
        super().__init__()
        self.cfg = cfg
        self.params = params or CrazyflieParams()
        p = self.params
        rows = [[1.0] * 4]
        rows += [[y for x, y in p.motor_xy], [-x for x, y in p.motor_xy],
                 [p.torque_to_thrust * c for c in p.prop_ccw]]
        # constants as buffers, so ``.to(device)`` moves them with the module
        self.register_buffer("mixer_inv",
                             torch.linalg.inv(torch.tensor(rows, dtype=torch.float64)).float())
        self.register_buffer("_tan_max_tilt", torch.tan(torch.tensor(cfg.max_tilt)))
        self.register_buffer("_rate_mask", torch.tensor([1.0, 1.0, 0.0]))  # no yaw-rate command
        self.register_buffer("_inertia", torch.tensor(p.inertia))

    def desired_velocity(self, obs: torch.Tensor, nudge: torch.Tensor | None = None
                         ) -> torch.Tensor:
        """The velocity field at the robot (``... x 3``). ``nudge`` (``... x 3``), a velocity
        added to the goal attraction, goes through the rest of the field: the turns around
        cylinders, the speed cap and the barriers (a behavior's teacher uses it)."""
        c = self.cfg
        rel = obs[..., 0:3]
        v_des = -rel * self.attraction_gain(rel.norm(dim=-1, keepdim=True))
        if nudge is not None:
            v_des = v_des + nudge

        neighbors = [self._neighbor(obs, k) for k in range(2)]
        for away, r in neighbors:  # a sideways nudge where neighbors come close
            wn = ((c.neighbor_influence - r) / c.neighbor_influence).clamp(0, 1)
            lateral = torch.stack([-away[..., 1], away[..., 0], torch.zeros_like(r[..., 0])], -1)
            v_des = v_des + 0.5 * wn * lateral

        sdf = obs[..., 31:40]
        d0 = sdf[..., 4:5]
        grad = torch.stack([sdf[..., 7] - sdf[..., 1], sdf[..., 5] - sdf[..., 3]], -1) / 0.2
        n = _normalize(torch.cat([grad, torch.zeros_like(d0)], -1))
        # circulation: inside the influence zone, turn the approach into a tangential motion
        w = self.obstacle_weight(obs)
        toward = (v_des * n).sum(-1, keepdim=True).clamp_max(0.0)
        tangent = torch.stack([-n[..., 1], n[..., 0], torch.zeros_like(n[..., 0])], -1)
        side = torch.tanh(4.0 * (v_des * tangent).sum(-1, keepdim=True) + 0.05)
        v_des = v_des - w * toward * n - w * side * tangent * toward
        # near a cylinder, slow down so a gap or the next cylinder never comes as a surprise
        cap = c.max_speed - (c.max_speed - c.near_speed) * w
        v_des = v_des * (cap / v_des.norm(dim=-1, keepdim=True).clamp_min(cap))
        for away, r in neighbors:  # barrier: approach speed <= push * (distance - stop)
            v_a = (v_des * away).sum(-1, keepdim=True)
            v_a_min = -c.neighbor_push * (r - c.neighbor_stop)
            v_des = v_des + (v_a_min - v_a).clamp_min(0.0) * away
        # the same barrier for the cylinder, last, so nothing pushes a robot into one
        v_n = (v_des * n).sum(-1, keepdim=True)
        v_n_min = -c.obstacle_push * (d0 - c.obstacle_stop)
        v_des = v_des + (v_n_min - v_n).clamp_min(0.0) * n
        z = obs[..., 18:19]
        lift = ((c.min_height - z) / c.min_height).clamp(0, 1)
        v_des = v_des + torch.cat([torch.zeros_like(v_des[..., :2]), lift], -1)
        return v_des

    def attraction_gain(self, dist: torch.Tensor) -> torch.Tensor:
        """The goal attraction's gain (1/s) at ``dist`` m from the goal: the attraction is
        ``-(p - g)`` times it, saturating at ``max_speed``."""
        c = self.cfg
        return c.goal_gain / (1 + c.goal_gain * dist / c.max_speed)

    def obstacle_weight(self, obs: torch.Tensor) -> torch.Tensor:
        """``... x 1``: 0 outside the nearest cylinder's influence zone, rising to 1 at the
        stop distance (how much the field turns and slows for it)."""
        c = self.cfg
        d0 = obs[..., SDF_CENTER:SDF_CENTER + 1]
        return ((c.obstacle_influence - d0) / (c.obstacle_influence - c.obstacle_stop)).clamp(0, 1)

    @staticmethod
    def _neighbor(obs: torch.Tensor, k: int) -> tuple[torch.Tensor, torch.Tensor]:
        """Unit vector away from neighbor ``k`` and its distance."""
        dp = obs[..., 19 + 6 * k: 22 + 6 * k]
        return -_normalize(dp), dp.norm(dim=-1, keepdim=True)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.track(obs, self.desired_velocity(obs))

    def track(self, obs: torch.Tensor, v_des: torch.Tensor) -> torch.Tensor:
        """Motor commands (``... x 4`` in [-1, 1]) of the cascaded controller flying the
        velocity ``v_des`` (``... x 3``, world frame) from the state in ``obs``."""
        c, p = self.cfg, self.params
        vel = obs[..., 3:6]
        rot = obs[..., 6:15].unflatten(-1, (3, 3))
        omega = obs[..., 15:18]
        acc = c.vel_gain * (v_des - vel)
        acc_xy = acc[..., :2]
        acc_xy = acc_xy * (c.max_acc_xy / acc_xy.norm(dim=-1, keepdim=True).clamp_min(
            c.max_acc_xy))
        acc_z = acc[..., 2:3].clamp(-c.max_acc_z, c.max_acc_z)
        force = torch.cat([acc_xy, acc_z + p.gravity], -1)
        horiz = force[..., :2].norm(dim=-1, keepdim=True)
        limit = force[..., 2:3].clamp_min(0.5 * p.gravity) * self._tan_max_tilt
        force = torch.cat([force[..., :2] * (limit / horiz.clamp_min(limit)),
                           force[..., 2:3].clamp_min(0.5 * p.gravity)], -1) * p.mass
        b3 = rot[..., :, 2]
        thrust = (force * b3).sum(-1, keepdim=True).clamp_min(0.0)
        err_world = torch.linalg.cross(b3, _normalize(force), dim=-1)
        err_body = (rot.transpose(-1, -2) @ err_world.unsqueeze(-1)).squeeze(-1)
        omega_des = c.att_gain * err_body * self._rate_mask
        inertia = self._inertia
        torque = inertia * c.rate_gain * (omega_des - omega)
        torque = torque + torch.linalg.cross(omega, inertia * omega, dim=-1)
        wrench = torch.cat([thrust, torque], -1)
        motors = wrench @ self.mixer_inv.T
        return (2 * motors / p.thrust_max - 1).clamp(-1, 1)
