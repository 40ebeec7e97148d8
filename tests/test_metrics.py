"""CF, SR, goal distance and time to goal, by hand."""

import torch

from clae_sdk.metrics import GoalTimer, summarize


def test_metrics_against_hand_computed_case():
    timer = GoalTimer((2, 2))
    timer.update(torch.tensor([[1.0, 0.5], [2.0, 2.0]]), torch.tensor([0.5, 0.5]), 0.8)
    timer.update(torch.tensor([[0.7, 0.1], [2.0, 2.0]]), torch.tensor([1.0, 1.0]), 0.8)
    free = torch.tensor([True, False])
    success = torch.tensor([[True, True], [False, False]])
    dist = torch.tensor([[0.1, 0.3], [2.0, 2.0]])
    m = summarize(free, success, dist, timer.first)
    assert m.collision_free_rate == 0.5 and m.success_rate == 0.5
    assert abs(m.goal_distance - 1.1) < 1e-6
    assert m.time_to_goal == 0.75 and m.reached == 0.5


def test_reaching_the_radius_itself_counts_and_nobody_reaching_gives_no_time():
    import math

    timer = GoalTimer((1, 2))
    timer.update(torch.tensor([[0.8, 0.81]]), torch.tensor([0.25]), 0.8)
    assert timer.first[0, 0] == 0.25 and bool(timer.first[0, 1].isnan())
    none = summarize(torch.tensor([True]), torch.tensor([[False, False]]),
                     torch.tensor([[3.0, 4.0]]), torch.full((1, 2), float("nan")))
    assert math.isnan(none.time_to_goal) and none.reached == 0.0
    assert none.as_dict() == {"episodes": 1, "collision_free_rate": 1.0, "success_rate": 0.0,
                              "goal_distance": 3.5, "time_to_goal": none.time_to_goal,
                              "reached": 0.0}


def test_each_env_s_time_goes_to_its_own_robots():
    timer = GoalTimer((2, 3))
    timer.update(torch.zeros(2, 3), torch.tensor([0.25, 0.5]), 0.8)
    assert timer.first.tolist() == [[0.25] * 3, [0.5] * 3]
