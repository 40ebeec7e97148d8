"""The altitude-band plugin: hand-computed reward and metrics, the head on a real simulator
state, registration through the entry point, and a tiny run of the SDK's steering env."""

from pathlib import Path

import pytest
import torch
from clae_altitude_band import Altitude, AltitudeBandBehavior, AltitudeBandConfig, OutsideBand

import clae_sdk
from clae_sdk.cli import main
from clae_sdk.plugins import get_registry
from clae_sdk.sim.core import Simulator

SHIPPED_SAE = Path(clae_sdk.__file__).parent / "artifacts" / "velocity" / "clae" / "sae"


class _State:
    """The fields the behavior reads, [E=1, N, 3]: robots at heights ``z``, goals ``to_goal``
    away."""

    def __init__(self, z, to_goal=(0.0, 0.0, 0.0)):
        self.pos = torch.tensor([[[0.0, 0.0, v] for v in z]])
        self.vel = torch.zeros_like(self.pos)
        self.goals = self.pos + torch.tensor(to_goal)


def test_reward_term_is_zero_inside_and_linear_outside():
    out = OutsideBand(low=1.0, high=2.0).compute(_State([0.5, 1.5, 2.0, 3.25]), None)
    assert out.shape == (1, 4)
    assert torch.allclose(out, torch.tensor([[0.5, 0.0, 0.0, 1.25]]))


def test_task_reward_is_band_and_normalised_goal_distance():
    behavior = AltitudeBandBehavior(AltitudeBandConfig(w_band=3.0, w_goal=0.25))
    state = _State([0.5, 1.5], to_goal=(3.0, 4.0, 0.0))  # |g - p| = 5 for both
    context = torch.tensor([[10.0, 5.0]])  # initial goal distances
    (w_band, band), (w_goal, goal) = behavior.task_reward(state, context)
    assert (w_band, w_goal) == (3.0, 0.25)
    assert torch.allclose(band, torch.tensor([[-0.5, 0.0]]))
    assert torch.allclose(goal, torch.tensor([[-0.5, -1.0]]))


def test_metrics_are_means_over_rows():
    # rows: inside, at the edge, 0.5 m below, 1.5 m above -> mean 0.5 m, half the rows outside
    record = {"position": torch.tensor([[0.0, 0.0, 1.5], [1.0, 2.0, 2.0],
                                        [0.0, 0.0, 0.5], [0.0, 0.0, 3.5]])}
    out = AltitudeBandBehavior().metrics(record)
    assert out == pytest.approx({"band_violation": 0.5, "time_outside_band": 0.5})
    inside = AltitudeBandBehavior().metrics({"position": torch.tensor([[0.0, 0.0, 1.2]])})
    assert inside == {"band_violation": 0.0, "time_outside_band": 0.0}


def test_probe_metric_reads_height():
    record = {"position": torch.tensor([[1.0, 2.0, 3.0], [0.0, 0.0, 1.5]])}
    assert Altitude().compute(record).tolist() == [3.0, 1.5]


def test_head_context_and_columns_on_a_simulator_state():
    sim = Simulator(2, 3, "o_random", noise=False, seed=5)
    sim.step(torch.zeros(2, 3, 4))  # falling: v_z < 0
    behavior = AltitudeBandBehavior(AltitudeBandConfig(low=1.2, high=2.5))
    state = sim.state
    context = behavior.reset(state, sim.world)
    assert torch.allclose(context, (sim.world.goals - sim.world.starts).norm(dim=-1))
    head = behavior.head(state, context)
    assert head.shape == (2, 3, behavior.head_dim) == (2, 3, 6)
    z = state.pos[..., 2]
    assert torch.allclose(head[..., 0], z - 1.2) and torch.allclose(head[..., 1], 2.5 - z)
    assert torch.allclose(head[..., 2], state.vel[..., 2]) and bool((head[..., 2] < 0).all())
    assert torch.allclose(head[..., 3:], state.goals - state.pos)
    columns = behavior.record_columns(state, context)
    assert list(columns) == ["position"] and torch.equal(columns["position"], state.pos)


def test_registered_through_the_entry_point():
    registry = get_registry()
    behavior = registry.get("behaviors", "altitude_band")
    assert isinstance(behavior, AltitudeBandBehavior)
    assert registry.entries["behaviors"]["altitude_band"].plugin == "altitude_band"
    assert (behavior.scenario, behavior.probe_metrics) == ("o_random", ("altitude",))
    assert registry.entries["probe_metrics"]["altitude"].plugin == "altitude_band"
    assert isinstance(registry.get("reward_terms", "outside_altitude_band"), OutsideBand)


def test_task_weights_are_exposed_to_run_files():
    from clae_sdk.runfile.task_weights import task_weight_fields

    fields = {f.name: f for f in task_weight_fields(AltitudeBandBehavior())}
    assert {n: f.default for n, f in fields.items()} == {"w_band": 2.0, "w_goal": 0.5}
    assert "outside the band" in fields["w_band"].help


def test_steering_env_runs_with_the_shipped_sae():
    from clae_sdk.steering.build import build_steering_env
    from clae_sdk.steering.env import SteeringEnvConfig

    config = SteeringEnvConfig(num_envs=2, num_drones=3, noise=False, episode_seconds=0.05)
    env = build_steering_env(SHIPPED_SAE, [52, 39], behavior="altitude_band", config=config)
    obs = env.reset(seed=1)
    assert obs.shape == (6, env.obs_dim) and env.obs_dim == 6 + 2 + env.num_params
    action = env.identity.reshape(1, -1).expand(6, -1)
    for _ in range(env.episode_steps):
        obs, reward, done, info = env.step(action)
        assert reward.shape == (6,) and bool(torch.isfinite(reward).all())
        assert bool(torch.isfinite(obs).all())
    assert bool(done.all()) and info["episodic_return"].shape == (6,)
    assert float(reward.max()) < 0.0  # the goal term alone is negative until the goal


def test_command_runs(capsys):
    assert main(["altitude-band", "--z", "2.5"]) == 0
    assert "0.50 m outside the band" in capsys.readouterr().out
