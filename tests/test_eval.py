import torch

from clae_sdk.eval import evaluate_policy
from clae_sdk.metrics import GoalTimer, summarize
from clae_sdk.plugins import get


def test_evaluation_is_bit_identical_across_runs_and_seeds_matter():
    expert = get("policies", "expert").load()
    a = evaluate_policy(expert, episodes=6, batch=3, episode_seconds=2.0, progress=False)
    b = evaluate_policy(expert, episodes=6, batch=3, episode_seconds=2.0, progress=False)
    c = evaluate_policy(expert, episodes=6, batch=3, episode_seconds=2.0, seed=5, progress=False)
    assert a == b
    assert a.episodes == 6
    assert a.goal_distance != c.goal_distance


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
