import dataclasses

import pytest
import torch
from steering_helpers import TargetEnv

from clae_sdk.errors import ClaeError
from clae_sdk.steering import PPOConfig, load_actor, train_ppo
from clae_sdk.steering.ppo_loss import gae
from clae_sdk.steering.scalars import COLUMNS, read_scalars

SMALL = PPOConfig(total_steps=64 * 8 * 12, num_steps=8, num_minibatches=4, update_epochs=5,
                  lr=3e-3)


def _mean(values):
    return sum(values) / len(values)


@pytest.mark.parametrize("head", ["beta", "gaussian", "gaussian_tanh"])
def test_ppo_improves_the_return_on_a_toy_env(head):
    history = train_ppo(TargetEnv(), dataclasses.replace(SMALL, head=head),
                        progress=False).history
    returns = [row["episodic_return"] for row in history]
    assert len(returns) == 12
    # a random policy scores about -2.4 per 4-step episode, the optimum 0
    assert _mean(returns[-3:]) > returns[0] + 0.6
    assert _mean(returns[-3:]) > -1.8


def test_gae_does_not_bootstrap_across_done():
    rewards = torch.tensor([[1.0], [2.0], [3.0]])
    values = torch.tensor([[0.5], [0.25], [0.125]])
    dones = torch.tensor([[False], [True], [False]])
    adv = gae(rewards, values, dones, torch.tensor([4.0]), gamma=0.9, lam=0.8)
    d2 = 3 + 0.9 * 4 - 0.125
    d1 = 2 - 0.25  # episode ends after step 1: no value of step 2, no later advantage
    d0 = 1 + 0.9 * 0.25 - 0.5
    assert torch.allclose(adv, torch.tensor([[d0 + 0.72 * d1], [d1], [d2]]))


class Interrupt(Exception):
    pass


def _interrupt_at(update):
    def callback(row, model):
        if row["update"] == update:
            raise Interrupt

    return callback


def test_resume_matches_an_uninterrupted_run(tmp_path):
    cfg = dataclasses.replace(SMALL, total_steps=64 * 8 * 6, update_epochs=2, checkpoint_every=2)
    full = train_ppo(TargetEnv(), cfg, tmp_path / "full", progress=False)
    with pytest.raises(Interrupt):  # dies after update 4; the last checkpoint is update 3's
        train_ppo(TargetEnv(), cfg, tmp_path / "cut", progress=False,
                  callbacks=[_interrupt_at(4)])
    assert len(read_scalars(tmp_path / "cut" / "scalars.csv")) == 5
    resumed = train_ppo(TargetEnv(), cfg, tmp_path / "cut", resume=True, progress=False)
    full_state, resumed_state = full.model.state_dict(), resumed.model.state_dict()
    assert all(torch.equal(full_state[k], resumed_state[k]) for k in full_state)
    strip = [{k: v for k, v in row.items() if k != "sps"} for row in full.history]
    assert strip == [{k: v for k, v in row.items() if k != "sps"} for row in resumed.history]
    rows = read_scalars(tmp_path / "cut" / "scalars.csv")
    assert [row["update"] for row in rows] == list(range(6))
    with pytest.raises(ClaeError, match="different config.*lr"):
        train_ppo(TargetEnv(), dataclasses.replace(cfg, lr=1e-3), tmp_path / "cut",
                  resume=True, progress=False)


def test_resume_of_an_env_without_state_restarts_it_from_a_seed(tmp_path):
    cfg = dataclasses.replace(SMALL, total_steps=64 * 8 * 3, update_epochs=1, checkpoint_every=1)
    with pytest.raises(Interrupt):
        train_ppo(TargetEnv(restorable=False), cfg, tmp_path, progress=False,
                  callbacks=[_interrupt_at(1)])
    result = train_ppo(TargetEnv(restorable=False), cfg, tmp_path, resume=True, progress=False)
    assert [row["update"] for row in result.history] == [0, 1, 2]


def test_a_checkpoint_older_than_a_config_field_resumes_with_its_default(tmp_path):
    cfg = dataclasses.replace(SMALL, total_steps=64 * 8 * 2, update_epochs=1)
    train_ppo(TargetEnv(), cfg, tmp_path, progress=False)
    path = tmp_path / "checkpoint.pt"
    state = torch.load(path, weights_only=False)
    for field in ("warm_start_episodes", "warm_start_window", "warm_start_lr"):
        del state["config"][field]  # as written before the field existed
    torch.save(state, path)
    longer = dataclasses.replace(cfg, total_steps=64 * 8 * 3)
    result = train_ppo(TargetEnv(), longer, tmp_path, resume=True, progress=False)
    assert [row["update"] for row in result.history] == [0, 1, 2]
    with pytest.raises(ClaeError, match="warm_start_episodes: 0 -> 2"):
        train_ppo(TargetEnv(), dataclasses.replace(longer, warm_start_episodes=2), tmp_path,
                  resume=True, progress=False)


def test_outputs_scalars_plot_checkpoint_and_a_loadable_actor(tmp_path):
    cfg = dataclasses.replace(SMALL, total_steps=64 * 8 * 3, update_epochs=1, head="gaussian")
    result = train_ppo(TargetEnv(truncate=True), cfg, tmp_path, progress=False)
    rows = read_scalars(tmp_path / "scalars.csv")
    assert tuple(rows[0]) == COLUMNS
    assert "episodic_return" in COLUMNS and "explained_variance" in COLUMNS
    assert len(rows) == len(result.history) == 3
    assert [row["global_step"] for row in rows] == [512, 1024, 1536]
    assert all(torch.isfinite(torch.tensor(list(row.values()))).all() for row in rows)
    assert (tmp_path / "scalars.png").stat().st_size > 0
    state = torch.load(tmp_path / "checkpoint.pt", weights_only=False)
    assert state["update"] == 2 and state["global_step"] == 1536
    actor = load_actor(tmp_path / "actor")
    obs = TargetEnv().reset(seed=5)
    assert torch.equal(actor.act(obs), result.model.act(obs))
    assert actor.head_name == "gaussian" and not any(p.requires_grad for p in actor.parameters())


def test_too_small_a_budget_is_a_clear_error():
    with pytest.raises(ClaeError, match="at least one batch"):
        train_ppo(TargetEnv(), dataclasses.replace(SMALL, total_steps=100), progress=False)


class ReportingEnv(TargetEnv):
    """Reports the returns of finished episodes in ``info`` instead of leaving it to PPO."""

    def __init__(self):
        super().__init__(restorable=False)
        self.running = torch.zeros(self.num_agents)

    def step(self, actions):
        obs, reward, done = super().step(actions)
        self.running += reward
        info = {"episodic_return": self.running[done].clone()}
        self.running[done] = 0.0
        return obs, reward, done, info


def test_episodic_return_from_info_equals_the_one_tracked_by_ppo():
    cfg = dataclasses.replace(SMALL, total_steps=64 * 8 * 2, update_epochs=1)
    reported = train_ppo(ReportingEnv(), cfg, progress=False).history
    tracked = train_ppo(TargetEnv(restorable=False), cfg, progress=False).history
    assert [r["episodic_return"] for r in reported] == pytest.approx(
        [r["episodic_return"] for r in tracked], rel=1e-6)


def test_reward_scale_changes_the_value_targets_but_not_the_logged_rewards():
    cfg = dataclasses.replace(SMALL, total_steps=64 * 8 * 2, update_epochs=1)
    plain = train_ppo(TargetEnv(restorable=False), cfg, progress=False).history
    scaled = train_ppo(TargetEnv(restorable=False), dataclasses.replace(cfg, reward_scale=0.1),
                       progress=False).history
    # the first rollout is the same (same seed, same initial policy): same raw rewards
    assert scaled[0]["step_reward"] == pytest.approx(plain[0]["step_reward"], rel=1e-6)
    assert scaled[0]["value_loss"] < plain[0]["value_loss"] / 10


@pytest.mark.parametrize("content", [b"", b"not a checkpoint at all", b"PK\x03\x04cut off"])
def test_a_corrupt_checkpoint_is_named_with_the_way_out(tmp_path, content):
    cfg = dataclasses.replace(SMALL, total_steps=64 * 8 * 2, update_epochs=1)
    (tmp_path / "checkpoint.pt").write_bytes(content)
    with pytest.raises(ClaeError, match=r"checkpoint\.pt: not a readable checkpoint .*"
                                        r"without --resume to start fresh, or delete the file"):
        train_ppo(TargetEnv(), cfg, tmp_path, resume=True, progress=False)


def test_a_checkpoint_that_holds_something_else_is_named(tmp_path):
    cfg = dataclasses.replace(SMALL, total_steps=64 * 8 * 2, update_epochs=1)
    torch.save([1, 2, 3], tmp_path / "checkpoint.pt")
    with pytest.raises(ClaeError, match=r"not a checkpoint \(holds a list\)"):
        train_ppo(TargetEnv(), cfg, tmp_path, resume=True, progress=False)
