"""The formation teacher: a distance-based nudge toward the squares, through the expert
pilot's field."""

import math
from types import SimpleNamespace

import torch
from clae_formation import FormationBehavior, FormationConfig
from clae_formation.teacher import GOAL_FADE, formation_nudge

from clae_sdk.policies.expert import ExpertPilot
from clae_sdk.runfile.task_weights import with_task_weights
from clae_sdk.sim.core import Simulator

GROUPS = torch.tensor([0, 0, 0, 0])
SQUARE = torch.tensor([[0.0, 0.0, 1.0], [0.5, 0.0, 1.0], [0.5, 0.5, 1.0], [0.0, 0.5, 1.0]])
STRETCHED = SQUARE.clone()
STRETCHED[2, :2] = torch.tensor([0.8, 0.8])  # robot 2 0.3 m out along the diagonal


def _nudge(pos, vel=None, goal_distance=5.0, obstacle_distance=2.0, gain=2.0,
           velocity_gain=0.5, max_speed=math.inf, fade=1.0):
    """The nudge of one group of four, every goal ``goal_distance`` away and the nearest
    cylinder ``obstacle_distance`` from every robot."""
    pos = pos.unsqueeze(0)
    vel = torch.zeros_like(pos) if vel is None else vel[None]
    goals = pos + torch.tensor([goal_distance, 0.0, 0.0])
    state = SimpleNamespace(pos=pos, vel=vel, goals=goals)
    obs = torch.zeros(1, 4, 40)
    obs[..., 31:40] = obstacle_distance
    return formation_nudge(state, obs, GROUPS, 0.5, gain, velocity_gain, ExpertPilot(),
                           max_speed, fade)[0]


def test_a_square_flying_together_is_not_nudged():
    nudge = _nudge(SQUARE, vel=torch.tensor([0.3, -0.2, 0.1]).expand(4, 3))
    assert torch.allclose(nudge, torch.zeros(4, 3), atol=1e-6)


def test_a_robot_out_of_its_corner_is_pulled_back_and_pulls_its_teammates():
    nudge = _nudge(STRETCHED, velocity_gain=0.0)
    # robot 2's sides are 0.854 m (0.5 wanted) and its diagonal 1.131 m (0.707), each
    # error along the unit vector to that teammate, 2 m/s per m
    side, diagonal = math.hypot(0.3, 0.8), math.sqrt(2.0) * 0.8
    expected = -2.0 * ((side - 0.5) * 1.1 / side + (diagonal - 0.5 * math.sqrt(2.0))
                       / math.sqrt(2.0))
    assert abs(float(nudge[2, 0]) - expected) < 1e-5 and nudge[2, 1] < -0.3
    assert nudge[0, 0] > 0 and nudge[0, 1] > 0  # the opposite corner toward it
    assert torch.equal(nudge[:, 2], torch.zeros(4))  # xy only


def test_a_slow_robot_is_sped_toward_its_teammates_velocity():
    vel = torch.tensor([[0.0, 0.0, 0.0], [0.6, 0.0, 0.0], [0.6, 0.0, 0.0], [0.6, 0.0, 0.0]])
    nudge = _nudge(SQUARE, vel=vel, gain=0.0)
    assert torch.allclose(nudge[0], torch.tensor([0.5 * 0.6, 0.0, 0.0]))


def test_the_nudge_is_capped_and_fades_near_a_cylinder_and_near_the_goal():
    free = _nudge(STRETCHED)
    cap = float(free.norm(dim=-1).min()) * 1.5
    capped = _nudge(STRETCHED, max_speed=cap)
    assert float(capped.norm(dim=-1).max()) <= cap + 1e-6 < float(free.norm(dim=-1).max())
    small = free.norm(dim=-1) < cap  # kept as they were; the others scaled down, not turned
    assert torch.allclose(capped[small], free[small])
    assert torch.allclose(torch.nn.functional.cosine_similarity(capped, free, dim=-1)[:, None],
                          torch.ones(4, 1), atol=1e-5)
    cfg = ExpertPilot().cfg
    at_stop = _nudge(STRETCHED, obstacle_distance=cfg.obstacle_stop)
    assert float(at_stop.abs().max()) < 1e-5
    half_way = (cfg.obstacle_influence + cfg.obstacle_stop) / 2
    assert torch.allclose(_nudge(STRETCHED, obstacle_distance=half_way), free / 2, atol=1e-5)
    assert torch.allclose(_nudge(STRETCHED, goal_distance=GOAL_FADE / 4), free / 4, atol=1e-5)
    near_both = {"goal_distance": GOAL_FADE / 4, "obstacle_distance": half_way}
    assert torch.allclose(_nudge(STRETCHED, fade=0.0, **near_both), free, atol=1e-5)
    assert torch.allclose(_nudge(STRETCHED, fade=0.5, **near_both),
                          free * (1 - 0.5 / 2) * (1 - 0.5 * 3 / 4), atol=1e-5)


def test_the_teacher_flies_the_expert_field_with_the_nudge():
    sim = Simulator(2, 8, "square_to_square", noise=False, seed=1)
    behavior = FormationBehavior()
    context = behavior.reset(sim.state, sim.world)
    for _ in range(100):
        sim.step(behavior.pilot(sim.obs))
    pilot, obs, cfg = ExpertPilot(), sim.obs, behavior.config
    nudge = formation_nudge(sim.state, obs, context.groups, 0.5, cfg.teacher_gain,
                            cfg.teacher_velocity_gain, pilot, cfg.teacher_max_nudge)
    assert float(nudge.norm(dim=-1).mean()) > 0.01  # the expert alone drifts off the squares
    taught = behavior.teacher_thrusts(sim.state, obs, context)
    assert torch.allclose(taught, pilot.track(obs, pilot.desired_velocity(obs, nudge)))
    assert not torch.allclose(taught, pilot(obs), atol=1e-3)


def test_the_teachers_speed_cap_lets_a_lagging_robot_catch_up():
    behind = SQUARE.clone()
    behind[0, 0] -= 0.3  # robot 0 0.3 m behind its corner; every goal 5 m ahead along x
    state = SimpleNamespace(pos=behind[None], vel=torch.zeros(1, 4, 3),
                            goals=behind[None] + torch.tensor([5.0, 0.0, 0.0]))
    obs = torch.zeros(1, 4, 40)
    obs[..., 0:3] = state.pos - state.goals
    obs[..., 18] = 1.0  # flying at 1 m, above the floor guard
    obs[..., 31:40] = 2.0  # no cylinder near
    speed = {}
    for cap in (1.0, 1.3):
        # as a run's [steer] sets it: a copy of the behavior with its config replaced
        stiff = FormationBehavior(FormationConfig(teacher_gain=4.0, teacher_max_nudge=1.0))
        assert stiff.pilot.cfg.max_speed == 1.0  # the original's teacher has flown already
        behavior = with_task_weights(stiff, {"teacher_max_speed": cap})
        context = behavior.reset(state, SimpleNamespace(groups=GROUPS, starts=behind[None],
                                                        goals=state.goals))
        cfg, pilot = behavior.config, behavior.pilot
        nudge = formation_nudge(state, obs, context.groups, 0.5, cfg.teacher_gain,
                                cfg.teacher_velocity_gain, pilot, cfg.teacher_max_nudge)
        speed[cap] = float(pilot.desired_velocity(obs, nudge)[0, 0].norm())
    assert speed[1.0] <= 1.0 + 1e-5 < 1.15 < speed[1.3] <= 1.3 + 1e-5
