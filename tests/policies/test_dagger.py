import dataclasses

import torch

from clae_sdk.policies.attention import AttentionNavPolicy
from clae_sdk.policies.dagger import BaseTrainConfig, collect, fit, train_base_policy
from clae_sdk.policies.expert import ExpertPilot

TINY = BaseTrainConfig(iterations=2, envs=8, episode_seconds=2.0, epochs=2, batch_size=512,
                       eval_episodes=4, eval_seconds=2.0)


def test_fit_reduces_imitation_error_on_expert_data():
    torch.manual_seed(0)
    student = AttentionNavPolicy()
    data = collect(student, ExpertPilot(), TINY, iteration=0)
    assert data["obs"].shape[1] == 40 and data["action"].shape[1] == 4
    with torch.no_grad():
        before = (student(data["obs"]) - data["action"]).pow(2).mean().item()
    opt = torch.optim.Adam(student.parameters(), lr=3e-3)
    after = fit(student, opt, data, dataclasses.replace(TINY, epochs=10), 0, 3e-3)
    assert after < 0.5 * before


def test_resume_gives_the_same_policy_as_an_uninterrupted_run(tmp_path):
    small = dataclasses.replace(TINY, envs=4, episode_seconds=1.0, eval_episodes=2,
                                eval_seconds=1.0)
    full = train_base_policy(tmp_path / "full", small, progress=False)
    one = dataclasses.replace(small, iterations=1)
    train_base_policy(tmp_path / "split", one, progress=False)
    resumed = train_base_policy(tmp_path / "split", small, resume=True, progress=False)
    assert [r["iteration"] for r in resumed] == [0, 1]
    assert resumed[-1]["loss"] == full[-1]["loss"]
    a = (tmp_path / "full" / "policy" / "policy.safetensors").read_bytes()
    b = (tmp_path / "split" / "policy" / "policy.safetensors").read_bytes()
    assert a == b
    assert (tmp_path / "full" / "data" / "iter_001.safetensors").is_file()
