"""The base policy shipped inside the package: present, frozen, and competent."""

import pytest

from clae_sdk.eval import evaluate_policy
from clae_sdk.plugins import get


@pytest.mark.parametrize("scenario", ["o_random", "square_to_square"])
def test_shipped_base_policy_passes_a_20_episode_smoke_evaluation(scenario):
    policy = get("policies", "base").load()
    assert not any(p.requires_grad for p in policy.parameters())
    metrics = evaluate_policy(policy, scenario, episodes=20, progress=False)
    assert metrics.collision_free_rate >= 0.95 - 1e-6, metrics  # at most 1 of 20 episodes
    assert metrics.success_rate >= 0.9, metrics
    assert metrics.goal_distance <= 0.5, metrics


def test_shipped_checkpoint_is_small_and_records_its_hash():
    import json
    from importlib import resources

    folder = resources.files("clae_sdk") / "artifacts" / "base_policy"
    config = json.loads((folder / "config.json").read_text())
    weights = folder / "policy.safetensors"
    assert len(weights.read_bytes()) < 32_000
    assert len(config["sha256"]) == 64
    assert config["architecture"] == "attention_nav" and config["hidden"] == 10
