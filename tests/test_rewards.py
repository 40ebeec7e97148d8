"""The common steering reward template and the shared goal term, by hand."""

from types import SimpleNamespace

import pytest
import torch

from clae_sdk.rewards import (
    MIN_START_DISTANCE,
    GoalShare,
    RewardWeights,
    start_distance,
    steering_reward,
)


def test_the_template_weighs_task_terms_and_charges_each_new_collision():
    track = torch.tensor([[-0.5, -1.0, 0.0]])
    goal = torch.tensor([[0.2, 0.0, -0.4]])
    collisions = torch.tensor([[0, 1, 2]])
    reward = steering_reward([(2.0, track), (0.5, goal)], collisions,
                             RewardWeights(w_stab=3.0, lambda_crash=10.0))
    task = 2.0 * track + 0.5 * goal
    # r_stab = -1[C > 0] once, and lambda_crash per collision
    expected = task - 3.0 * torch.tensor([[0.0, 1.0, 1.0]]) - 10.0 * collisions.float()
    assert torch.allclose(reward, expected)


def test_the_template_s_defaults_are_the_design_s():
    weights = RewardWeights()
    assert (weights.w_stab, weights.lambda_crash) == (2.0, 50.0)
    reward = steering_reward([], torch.tensor([[0, 1]]))
    assert reward.dtype == torch.float32
    assert reward.tolist() == [[0.0, -52.0]]


def test_goal_share_is_the_share_of_the_start_distance_left():
    world = SimpleNamespace(starts=torch.tensor([[[0.0, 0, 1], [1.0, 1, 1]]]),
                            goals=torch.tensor([[[3.0, 4, 1], [1.0, 1.05, 1]]]))
    distance = start_distance(world)
    # 5 m, and a start 0.05 m from its goal counts as MIN_START_DISTANCE
    assert torch.allclose(distance, torch.tensor([[5.0, MIN_START_DISTANCE]]))
    state = SimpleNamespace(goals=world.goals, pos=torch.tensor([[[0.0, 4, 1], [1.0, 1, 1]]]))
    share = GoalShare().compute(state, SimpleNamespace(start_distance=distance))
    assert share[0].tolist() == pytest.approx([-3.0 / 5.0, -0.05 / MIN_START_DISTANCE])
