from clae_sdk.eval import evaluate_policy
from clae_sdk.plugins import get


def test_evaluation_is_bit_identical_across_runs_and_seeds_matter():
    expert = get("policies", "expert").load()
    a = evaluate_policy(expert, episodes=6, batch=3, episode_seconds=2.0, progress=False)
    b = evaluate_policy(expert, episodes=6, batch=3, episode_seconds=2.0, progress=False)
    c = evaluate_policy(expert, episodes=6, batch=3, episode_seconds=2.0, seed=5, progress=False)
    assert a == b
    assert a.episodes == 6
    assert a.goal_distance != c.goal_distance
