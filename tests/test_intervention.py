import pytest
import torch
from torch import nn

from clae_sdk.errors import ClaeError
from clae_sdk.intervention import InterventionPoint
from clae_sdk.policies.attention import AttentionNavPolicy


@pytest.fixture
def policy():
    torch.manual_seed(0)
    return AttentionNavPolicy().eval()


def test_no_edit_is_bit_identical(policy):
    obs = torch.randn(5, 8, 40)  # envs x robots x obs
    point = InterventionPoint("fused")
    plain = policy(obs)
    assert torch.equal(point.run(policy, lambda x: None, obs), plain)
    assert torch.equal(point.run(policy, lambda x: x.clone(), obs), plain)


def test_read_gives_30d_fused_with_leading_dims(policy):
    x = InterventionPoint("fused").read(policy, torch.randn(3, 8, 40))
    assert x.shape == (3, 8, 30)


def test_replacement_changes_output_and_matches_manual_split(policy):
    obs = torch.randn(4, 8, 40)
    point = InterventionPoint("fused")
    x = point.read(policy, obs)
    x_new = x + 0.5
    expected = torch.tanh(policy.head(policy.feed_forward(x_new)))
    assert torch.allclose(point.run(policy, x_new, obs), expected)
    assert not torch.allclose(point.run(policy, x_new, obs), policy(obs))


def test_hooks_removed_after_exception(policy):
    point = InterventionPoint("fused")
    obs = torch.randn(2, 40)

    def boom(x):
        raise RuntimeError("edit failed")

    with pytest.raises(RuntimeError):
        point.run(policy, boom, obs)
    assert not policy.fused._forward_hooks
    assert torch.equal(policy(obs), policy(obs))


def test_paths_with_indices_and_input_side():
    model = nn.Sequential(nn.Linear(3, 4), nn.Tanh(), nn.Sequential(nn.Linear(4, 2)))
    obs = torch.randn(6, 3)
    hidden = InterventionPoint("[1]").read(model, obs)
    assert torch.allclose(hidden, torch.tanh(model[0](obs)))
    inner = InterventionPoint("2.0", side="input")
    assert torch.allclose(inner.read(model, obs), hidden)
    zeroed = inner.run(model, torch.zeros_like(hidden), obs)
    assert torch.allclose(zeroed, model[2][0].bias.expand(6, 2))


def test_bad_path_and_bad_shape_are_clear(policy):
    with pytest.raises(ClaeError, match="no submodule 'nope'.*children: self_encoder"):
        InterventionPoint("nope").resolve(policy)
    with pytest.raises(ClaeError, match=r"shape \(2, 5\), expected \(2, 30\)"):
        InterventionPoint("fused").run(policy, torch.zeros(2, 5), torch.randn(2, 40))
