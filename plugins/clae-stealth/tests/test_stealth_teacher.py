"""The stealth teacher: cost-to-go maps round the cameras' zones, and the expert's field
flown along them."""

import math

import torch
from clae_stealth import StealthBehavior
from clae_stealth.teacher import GOAL_FADE, route_maps, routed_nudge

from clae_sdk.policies.expert import ExpertPilot
from clae_sdk.policies.loading import load_policy_spec
from clae_sdk.steering.evaluate import evaluate_method
from clae_sdk.steering.methods import BaseMethod, SteeringMethod

ROOM = ((-5.0, -5.0), (5.0, 5.0))
AWAY = torch.tensor([[[0.0, 9.0, 0.0, 1.0]]])  # a camera outside the room, facing away
# a camera at (0, -2) facing +y: its zone is the half-disc y > -2 of radius 2.5 about it
BETWEEN = torch.tensor([[[0.0, -2.0, 0.0, 1.0]]])


def _maps(cameras, goal, penalty=1.0, margin=0.25, obstacles=None, clearance=0.2):
    goals = torch.tensor([[goal + [1.0]]])
    return route_maps(cameras, 2.5, goals, *ROOM, penalty=penalty, margin=margin,
                      obstacles=obstacles, obstacle_radius=0.3, clearance=clearance)


def test_with_no_zone_in_the_way_the_cost_to_go_is_the_distance_and_points_at_the_goal():
    maps = _maps(AWAY, [0.0, 0.0])
    at = torch.tensor([[[3.0, 4.0]]])
    # 16-connected moves: at most 2.7 % longer than the straight line
    assert 5.0 - 1e-4 <= float(maps.sample(at)) <= 5.0 * 1.027
    direction = maps.direction(at)[0, 0]
    assert float(direction @ torch.tensor([-0.6, -0.8])) > math.cos(math.radians(4))


def test_a_zone_in_the_way_is_flown_round_when_that_is_cheaper():
    goal, below = [0.3, 4.0], torch.tensor([[[0.3, -2.4]]])  # 0.4 m below the zone's edge
    free, priced, steep = (_maps(BETWEEN, goal, penalty=p) for p in (0.0, 1.0, 10.0))
    straight = 6.4
    assert abs(float(free.sample(below)) - straight) < 0.01
    assert float(free.direction(below)[0, 0, 1]) > 0.99  # penalty 0: straight through
    # penalty 10: 2.5 m through the zone would cost 25 m more; round its side is cheaper,
    # and the way starts sideways, round the nearer side
    assert straight + 1.0 < float(steep.sample(below)) < straight + 5.0
    assert float(steep.direction(below)[0, 0, 0]) > 0.7
    # penalty 1: through costs 2.5 m more (plus the margins' ramps), less than round
    assert straight + 2.5 < float(priced.sample(below)) < straight + 2.5 + 0.3
    assert float(priced.direction(below)[0, 0, 1]) > 0.9


def test_a_cylinder_in_the_way_is_flown_round():
    clear = _maps(AWAY, [2.0, 0.0])
    blocked = _maps(AWAY, [2.0, 0.0], obstacles=torch.tensor([[[0.0, 0.1]]]))
    at = torch.tensor([[[-1.0, 0.0]]])  # 0.4 m from the cylinder's clearance
    assert float(clear.direction(at)[0, 0, 0]) > 0.99
    assert float(blocked.sample(at)) > float(clear.sample(at))
    assert float(blocked.direction(at)[0, 0, 1]) < -0.3  # round the side it is on


def test_a_wider_clearance_keeps_the_route_further_from_a_cylinder():
    cylinder = torch.tensor([[[0.0, 0.0]]])
    near, wide = (_maps(AWAY, [2.0, 0.0], obstacles=cylinder, clearance=c) for c in (0.2, 0.45))
    at = torch.tensor([[[0.0, 0.9]]])  # 0.6 m from the surface; the straight way passes 0.52
    straight = math.hypot(2.0, 0.9)
    # 0.2 m: the way is 0.32 m from the clearance, past the 0.25 m margin, so it is free
    assert abs(float(near.sample(at)) - straight) < 0.03 * straight  # measured 2.21 of 2.19
    # 0.45 m: the start and the way are inside the margin's ramp, which costs (2.35)
    assert float(wide.sample(at)) > straight + 0.1
    # the way heads toward the goal (y -0.23) at 0.2 m, away from the cylinder (+0.58) at 0.45
    assert float(near.direction(at)[0, 0, 1]) < 0 < 0.3 < float(wide.direction(at)[0, 0, 1])


def test_the_nudge_leaves_a_free_straight_way_alone_and_is_zero_near_the_goal():
    pilot = ExpertPilot()
    pos = torch.tensor([[[2.0, 1.0, 1.0], [0.1, 0.1, 1.0]]])
    maps = route_maps(AWAY, 2.5, torch.tensor([[[0.0, 0.0, 1.0]] * 2]), *ROOM)
    obs = torch.zeros(1, 2, 40)
    obs[..., 0:3] = pos - torch.tensor([0.0, 0.0, 1.0])
    nudge = routed_nudge(maps, pos, obs, pilot)[0]
    assert float(nudge[0].norm()) < 0.1 and float(nudge[0, 2]) == 0.0  # at most a speed-up
    assert float(pos[0, 1, :2].norm()) < GOAL_FADE and torch.equal(nudge[1], torch.zeros(3))


class _Teacher(SteeringMethod):
    name = "teacher"

    def start(self, sim, behavior, context):
        self.behavior = behavior

    def actions(self, obs, state, context):
        return self.behavior.teacher_thrusts(state, obs, context)


def test_the_teacher_hides_and_still_arrives():
    behavior = StealthBehavior()
    teacher = evaluate_method(_Teacher(), behavior, 8, batch=8, progress=False)
    base = evaluate_method(BaseMethod(load_policy_spec("base")), behavior, 8, batch=8,
                           progress=False)
    # measured: 2,966 -> 293 events per episode, both at 100 % CF and SR
    assert teacher["watchability"] < base["watchability"] / 4
    assert teacher["collision_free_rate"] >= base["collision_free_rate"]
    assert teacher["success_rate"] >= base["success_rate"] - 0.05
