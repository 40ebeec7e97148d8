"""The stealth behavior's teacher: the expert pilot's field routed around the cameras' zones.

A route map per robot: the cost-to-go to its goal over an xy grid of the room (``step`` m
cells, 16-connected), where a metre costs ``1 + penalty * clamp(1 - d / margin, 0, 1)``,
``d`` the signed distance to the nearest zone (:func:`~clae_sdk.sim.cameras.zone_distance`),
wall or cylinder (from ``CYLINDER_CLEARANCE`` outside its surface): ``1 + penalty``
inside a zone, falling to 1 at ``margin`` outside it. The teacher replaces the field's
straight goal attraction by one down the map's gradient, as fast as the expert's
attraction from the cost-to-go away, so a robot takes the cheapest way round the zones;
the turns around cylinders, the speed cap and the barriers of
:meth:`~clae_sdk.policies.expert.ExpertPilot.desired_velocity` still hold. Within
``GOAL_FADE`` of the goal the attraction is the straight one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
import torch.nn.functional as F

from clae_sdk.policies.expert import ExpertPilot
from clae_sdk.sim.cameras import zone_distance

CYLINDER_CLEARANCE = 0.2  # default m outside a cylinder's surface where it counts as a zone
GOAL_FADE = 0.3  # m from the goal where the route gives way to the straight attraction
# 16-connected moves (the 8 neighbours and the knight's moves): a path's heading is off
# the straight line by at most 13 degrees, its length by at most 2.7 %
_MOVES = [(dx, dy) for dx in range(-2, 3) for dy in range(-2, 3)
          if max(abs(dx), abs(dy)) == 1 or abs(dx * dy) == 2]


@dataclass(frozen=True)
class RouteMaps:
    """Cost-to-go maps ``values`` [M, X, Y] on the grid ``low + step * (i, j)``, and which
    map each robot uses, ``index`` [E, N]."""

    values: torch.Tensor
    index: torch.Tensor
    low: tuple[float, float]
    step: float

    def sample(self, xy: torch.Tensor) -> torch.Tensor:
        """[E, N] the robots' cost-to-go at ``xy`` [E, N, 2] (bilinear, clamped to the room)."""
        values, (_, nx, ny) = self.values, self.values.shape
        cell = (xy - xy.new_tensor(self.low)) / self.step
        x, y = cell[..., 0].clamp(0, nx - 1), cell[..., 1].clamp(0, ny - 1)
        i, j = x.floor().long().clamp(max=nx - 2), y.floor().long().clamp(max=ny - 2)
        fx, fy = x - i, y - j
        k = self.index
        return ((values[k, i, j] * (1 - fy) + values[k, i, j + 1] * fy) * (1 - fx)
                + (values[k, i + 1, j] * (1 - fy) + values[k, i + 1, j + 1] * fy) * fx)

    def direction(self, xy: torch.Tensor) -> torch.Tensor:
        """[E, N, 2] unit direction of steepest descent of the cost-to-go at ``xy``."""
        h = self.step
        dx, dy = xy.new_tensor([h, 0.0]), xy.new_tensor([0.0, h])
        grad = torch.stack([self.sample(xy + dx) - self.sample(xy - dx),
                            self.sample(xy + dy) - self.sample(xy - dy)], -1)
        return -grad / grad.norm(dim=-1, keepdim=True).clamp_min(1e-9)


def route_maps(cameras: torch.Tensor, radius: float, goals: torch.Tensor,
               low: tuple[float, float], high: tuple[float, float], step: float = 0.1,
               penalty: float = 1.0, margin: float = 0.25,
               obstacles: torch.Tensor | None = None, obstacle_radius: float = 0.0,
               clearance: float = CYLINDER_CLEARANCE) -> RouteMaps:
    """The route maps (module doc) of every robot's goal ``goals`` [E, N, >=2] under its
    env's ``cameras`` [E, C, 4] and, when given, cylinders ``obstacles`` [E, O, 2] (counted
    as zones from ``clearance`` outside their surface): one map per distinct (env, goal)."""
    e, n = goals.shape[:2]
    world = cameras.reshape(e, -1)
    if obstacles is not None:
        world = torch.cat([world, obstacles.reshape(e, -1)], -1)
    keys = torch.cat([world[:, None].expand(e, n, -1), goals[..., :2]], -1)
    unique, index = torch.unique(keys.reshape(e * n, -1), dim=0, return_inverse=True)
    m, c = len(unique), cameras.shape[1]
    xs = torch.arange(low[0], high[0] + step / 2, step, dtype=goals.dtype, device=goals.device)
    ys = torch.arange(low[1], high[1] + step / 2, step, dtype=goals.dtype, device=goals.device)
    cells = torch.stack(torch.meshgrid(xs, ys, indexing="ij"), -1)  # [X, Y, 2]
    points = cells.expand(m, -1, -1, -1)
    d = zone_distance(points, unique[:, :4 * c].reshape(m, c, 4), radius).amin(-1)
    wall = torch.minimum(cells - cells.new_tensor(low), cells.new_tensor(high) - cells)
    d = torch.minimum(d, wall.amin(-1))  # the walls count as zones
    if obstacles is not None:
        axes = unique[:, 4 * c:-2].reshape(m, 1, 1, -1, 2)
        surface = (points.unsqueeze(-2) - axes).norm(dim=-1).amin(-1) - obstacle_radius
        d = torch.minimum(d, surface - clearance)
    cost = 1 + penalty * (1 - d / margin).clamp(0, 1)  # [M, X, Y] per metre
    values = _cost_to_go(cost, unique[:, -2:], xs[0], ys[0], step)
    return RouteMaps(values, index.reshape(e, n), (float(xs[0]), float(ys[0])), step)


def _cost_to_go(cost: torch.Tensor, goals: torch.Tensor, x0: torch.Tensor, y0: torch.Tensor,
                step: float) -> torch.Tensor:
    """[M, X, Y] the least path cost from every cell to the cell of each goal [M, 2]
    (Bellman iterations over 16-connected moves, each costing its length times the mean of
    its two cells' costs)."""
    m, nx, ny = cost.shape
    inf = torch.finfo(cost.dtype).max / 4
    gi = ((goals[:, 0] - x0) / step).round().long().clamp(0, nx - 1)
    gj = ((goals[:, 1] - y0) / step).round().long().clamp(0, ny - 1)
    pad = (2, 2, 2, 2)
    padded = F.pad(torch.full_like(cost, inf), pad, value=inf)
    values = padded[:, 2:2 + nx, 2:2 + ny]  # a view: updates reach the shifted reads
    values[torch.arange(m), gi, gj] = 0.0
    padded_cost = F.pad(cost, pad, value=inf)
    edges = [(padded[:, 2 + dx:2 + dx + nx, 2 + dy:2 + dy + ny], step * math.hypot(dx, dy)
              * 0.5 * (cost + padded_cost[:, 2 + dx:2 + dx + nx, 2 + dy:2 + dy + ny]))
             for dx, dy in _MOVES]
    through = torch.empty_like(cost)
    for _ in range(4 * (nx + ny)):
        before = values.clone()
        for neighbor, edge in edges:  # in place, so one sweep carries a value many cells
            torch.add(neighbor, edge, out=through)
            torch.minimum(values, through, out=values)
        if torch.equal(before, values):
            break
    return values.contiguous()


def routed_nudge(maps: RouteMaps, pos: torch.Tensor, obs: torch.Tensor, pilot: ExpertPilot
                 ) -> torch.Tensor:
    """[E, N, 3] the velocity that turns the expert's goal attraction (``obs[..., 0:3]`` is
    ``p - g``) into one along the route, in xy, as fast as the expert's attraction from the
    cost-to-go away (the route is longer than the straight line); zero within
    ``GOAL_FADE`` of the goal and in z."""
    rel = obs[..., 0:3]
    dist = rel.norm(dim=-1, keepdim=True)
    attraction = -rel * pilot.attraction_gain(dist)
    left = torch.maximum(maps.sample(pos[..., :2]).unsqueeze(-1), dist)
    routed = maps.direction(pos[..., :2]) * (left * pilot.attraction_gain(left))
    nudge = (routed - attraction[..., :2]) * (dist > GOAL_FADE)
    return torch.cat([nudge, torch.zeros_like(nudge[..., :1])], -1)
