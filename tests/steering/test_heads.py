import math

import pytest
import torch
from torch.distributions import Beta, Normal, TransformedDistribution
from torch.distributions.transforms import TanhTransform

from clae_sdk.errors import UnknownNameError
from clae_sdk.steering.actor_critic import ActorCritic
from clae_sdk.steering.heads import (
    BETA_EPS,
    HEADS,
    BetaDistribution,
    make_head,
    tanh_log_det_jacobian,
)

LOW, HIGH = torch.tensor([0.5, -0.1]), torch.tensor([10.0, 0.1])


def _all_finite(*tensors):
    return all(bool(torch.isfinite(t).all()) for t in tensors)


def _grads_finite(module):
    return all(p.grad is None or bool(torch.isfinite(p.grad).all()) for p in module.parameters())


def _extreme_features(n=6, width=8):
    g = torch.Generator().manual_seed(0)
    scales = torch.tensor([1e-3, 1.0, 1e2, 1e4, -1e4, 1e6]).repeat_interleave(n // 6)
    return torch.randn(n, width, generator=g) * scales.unsqueeze(1)


@pytest.mark.parametrize("name", sorted(HEADS))
def test_every_head_has_one_interface_and_stays_in_the_box(name):
    torch.manual_seed(0)
    head = make_head(name, 8, LOW, HIGH)
    for features in (torch.randn(256, 8), _extreme_features(1200)):
        dist = head(features)
        u = dist.sample()
        assert u.shape == (len(features), 2)
        for value in (u, dist.deterministic()):
            action = dist.to_action(value)
            assert bool(((action >= LOW) & (action <= HIGH)).all())
        assert dist.log_prob(u).shape == dist.entropy().shape == (len(features),)
        assert _all_finite(dist.log_prob(u), dist.entropy())


def test_beta_starts_broad_at_alpha_beta_169():
    dist = make_head("beta", 8, LOW, HIGH)(torch.randn(32, 8))
    assert torch.allclose(dist.alpha, torch.full_like(dist.alpha, 1 + math.log(2)), atol=0.02)
    assert torch.allclose(dist.beta, torch.full_like(dist.beta, 1 + math.log(2)), atol=0.02)


def test_beta_log_prob_and_gradients_finite_at_the_bounds_and_extreme_logits():
    torch.manual_seed(0)
    head = make_head("beta", 8, LOW, HIGH)
    dist = head(_extreme_features(600))
    n = dist.alpha.shape[0]
    edge = torch.tensor([0.0, 1.0, 1e-12, 1 - 1e-9, BETA_EPS, 1 - BETA_EPS, 0.5])
    u = edge[torch.arange(n * 2) % len(edge)].reshape(n, 2)
    logp = dist.log_prob(u)
    assert logp.dtype == torch.float32 and _all_finite(logp, dist.entropy())
    (logp.sum() + dist.entropy().sum()).backward()
    assert _grads_finite(head)
    # samples of near-degenerate Betas land on the clamp, not on 0 or 1
    d = BetaDistribution(torch.tensor([[1e7, 1.0]]).repeat(512, 1),
                         torch.tensor([[1.0, 1e7]]).repeat(512, 1), LOW, HIGH)
    s = d.sample()
    assert bool(((s >= BETA_EPS) & (s <= 1 - BETA_EPS)).all())
    assert _all_finite(d.log_prob(s))


def test_beta_log_prob_matches_torch_beta_in_float64():
    g = torch.Generator().manual_seed(1)
    alpha, beta = 1 + 5 * torch.rand(100, 2, generator=g), 1 + 5 * torch.rand(100, 2, generator=g)
    u = 0.01 + 0.98 * torch.rand(100, 2, generator=g)
    ours = BetaDistribution(alpha, beta, LOW, HIGH)
    ref = Beta(alpha.double(), beta.double())
    assert torch.allclose(ours.log_prob(u).double(), ref.log_prob(u.double()).sum(-1), atol=1e-5)
    assert torch.allclose(ours.entropy().double(), ref.entropy().sum(-1), atol=1e-5)
    assert torch.allclose(ours.deterministic(), alpha / (alpha + beta))
    assert torch.allclose(ours.to_action(u), LOW + u * (HIGH - LOW))


def test_gaussian_clips_the_action_but_scores_the_unclipped_sample():
    head = make_head("gaussian", 8, LOW, HIGH)
    with torch.no_grad():
        head.log_std.fill_(3.0)  # std 20: most samples fall outside [-1, 1]
    dist = head(torch.randn(512, 8))
    z = dist.sample()
    assert bool((z.abs() > 1).any())
    ref = Normal(dist.mean, dist.log_std.exp()).log_prob(z).sum(-1)
    assert torch.allclose(dist.log_prob(z), ref)
    assert torch.equal(dist.to_action(torch.tensor([[-5.0, 5.0]])), torch.tensor([[0.5, 0.1]]))
    far = torch.full((512, 2), 1e6)
    dist.log_prob(far).sum().backward()
    assert _all_finite(dist.log_prob(far)) and _grads_finite(head)


def test_tanh_log_prob_finite_for_huge_z_and_matches_reference():
    head = make_head("gaussian_tanh", 8, LOW, HIGH)
    dist = head(torch.randn(6, 8))
    z = torch.tensor([[1e3, -1e3], [50.0, -50.0], [20.0, -20.0], [0.0, 1e-8],
                      [1e4, -1e4], [3.0, -3.0]])
    logp = dist.log_prob(z)
    (logp.sum() + dist.entropy().sum()).backward()
    assert _all_finite(logp, dist.entropy()) and _grads_finite(head)
    assert bool(((dist.to_action(z) >= LOW) & (dist.to_action(z) <= HIGH)).all())
    # the safe log-det equals log(1 - tanh^2) where the naive form is accurate
    x = torch.linspace(-4, 4, 81, dtype=torch.float64)
    assert torch.allclose(tanh_log_det_jacobian(x), torch.log(1 - torch.tanh(x) ** 2))
    # against torch's TransformedDistribution, away from saturation
    g = torch.Generator().manual_seed(2)
    mean, std = torch.randn(50, 2, generator=g), 0.3 + torch.rand(50, 2, generator=g)
    z = mean + std * torch.randn(50, 2, generator=g)
    ours = type(dist)(mean, std.log(), LOW, HIGH)
    ref = TransformedDistribution(Normal(mean.double(), std.double()), [TanhTransform()])
    expected = ref.log_prob(torch.tanh(z.double())).sum(-1)
    assert torch.allclose(ours.log_prob(z).double(), expected, atol=1e-4)
    assert torch.allclose(ours.to_action(ours.deterministic()),
                          (HIGH + LOW) / 2 + (HIGH - LOW) / 2 * torch.tanh(mean))


def test_unknown_head_lists_the_known_ones():
    with pytest.raises(UnknownNameError, match="beta, gaussian, gaussian_tanh"):
        make_head("cauchy", 4, LOW, HIGH)


@pytest.mark.parametrize("name", sorted(HEADS))
def test_a_head_can_start_at_a_given_action(name):
    low, high = torch.tensor([0.5, 0.5, -0.1, -0.1]), torch.tensor([10.0, 10.0, 0.1, 0.1])
    identity = torch.tensor([1.0, 1.0, 0.0, 0.0])
    model = ActorCritic(6, low, high, name, hidden=16, start=identity)
    actions = model.act(torch.randn(32, 6))
    assert (((actions - identity) / (high - low)).abs() < 0.01).all()
    samples = model.distribution(torch.randn(512, 6))
    spread = samples.to_action(samples.sample())
    assert (spread.std(0) > 0).all()  # still explores
    assert ((spread >= low) & (spread <= high)).all()


def test_a_narrow_start_near_a_bound_keeps_its_mean():
    """The affine identity m = 1 sits at u = 0.053 of [0.5, 10]: with concentration 8 the
    larger Beta parameter is 144 (its inverse softplus must not overflow)."""
    from clae_sdk.steering.heads import BetaHead

    head = BetaHead(4, torch.tensor([0.5, -0.1]), torch.tensor([10.0, 0.1]))
    head.start_at(torch.tensor([1.0, 0.0]), concentration=8.0)
    dist = head(torch.zeros(1, 4))
    assert torch.allclose(dist.to_action(dist.deterministic()), torch.tensor([[1.0, 0.0]]),
                          atol=1e-5)
    assert torch.allclose(dist.alpha, torch.tensor([[8.0, 8.0]]))
    assert float(dist.beta.detach()[0, 0]) == pytest.approx(8.0 * 18.0)  # 8 (1 - u) / u
    with pytest.raises(ValueError, match="must be > 1"):
        head.start_at(torch.tensor([1.0, 0.0]), concentration=1.0)


@pytest.mark.parametrize("name", sorted(HEADS))
def test_a_head_on_a_batch_of_any_rank_equals_it_on_the_flattened_batch(name):
    """[E, N, features] (envs x robots, as the steering env feeds it) scores and samples
    per robot exactly as the flattened [E N, features] batch does."""
    torch.manual_seed(0)
    head = make_head(name, 8, LOW, HIGH)
    with torch.no_grad():  # non-trivial, unequal parameters in every output
        for p in head.parameters():
            p.copy_(torch.randn_like(p))
    features = torch.randn(3, 5, 8)
    flat, batched = head(features.reshape(15, 8)), head(features)
    u = flat.sample().clamp(0.1, 0.9) if name == "beta" else flat.sample()
    assert batched.log_prob(u.reshape(3, 5, 2)).shape == (3, 5)
    assert torch.allclose(batched.log_prob(u.reshape(3, 5, 2)).reshape(15), flat.log_prob(u))
    assert batched.deterministic().shape == (3, 5, 2)
    assert torch.allclose(batched.deterministic().reshape(15, 2), flat.deterministic())
    if name != "gaussian_tanh":  # its entropy is a one-sample estimate
        assert torch.allclose(batched.entropy().reshape(15), flat.entropy())
    assert batched.entropy().shape == (3, 5)
    for value in (batched.log_prob(u.reshape(3, 5, 2)), batched.entropy(), batched.sample()):
        assert value.dtype == torch.float32


def test_the_box_is_float32_from_ints_or_float64_and_needs_high_above_low_everywhere():
    from clae_sdk.steering.heads import _box

    low, high = _box((0, -1), torch.tensor([10.0, 1.0], dtype=torch.float64), 2)
    assert low.dtype == high.dtype == torch.float32
    assert low.tolist() == [0.0, -1.0] and high.tolist() == [10.0, 1.0]
    with pytest.raises(ValueError, match="high > low everywhere"):
        _box((0.0, 1.0), (1.0, 1.0), 2)


@pytest.mark.parametrize("name", sorted(HEADS))
def test_a_scalar_box_with_an_action_dim_gives_that_many_actions(name):
    head = make_head(name, 4, 0.0, 1.0, action_dim=3)
    assert head.action_dim == 3 and head.low.shape == head.high.shape == (3,)
    assert head(torch.randn(2, 4)).sample().shape == (2, 3)


def test_the_beta_mean_is_kept_inside_the_stored_bounds():
    big, one = torch.tensor([[1e9, 1.0]]), torch.tensor([[1.0, 1e9]])
    dist = BetaDistribution(big, one, LOW, HIGH)
    bounds = torch.tensor([1.0 - BETA_EPS, BETA_EPS])  # float32, as the means are
    assert torch.equal(dist.deterministic()[0], bounds)


def test_beta_logits_are_clamped_before_the_softplus():
    from clae_sdk.steering.heads import BETA_LOGIT_LIMIT

    head = make_head("beta", 2, LOW, HIGH)
    with torch.no_grad():
        head.logits.weight.zero_()
        head.logits.bias.copy_(torch.tensor([1e4, -1e4, -1e4, 1e4]))
    dist = head(torch.zeros(1, 2))
    assert dist.alpha[0].tolist() == pytest.approx([1.0 + BETA_LOGIT_LIMIT, 1.0])
    assert dist.beta[0].tolist() == pytest.approx([1.0, 1.0 + BETA_LOGIT_LIMIT])


def test_unit_coordinates_are_float32_and_kept_off_the_bounds():
    from clae_sdk.steering.heads import START_MARGIN

    head = make_head("beta", 2, LOW, HIGH)
    u = head.unit(torch.tensor([0.0, 0.0], dtype=torch.float64))
    assert u.dtype == torch.float32
    assert u.tolist() == pytest.approx([START_MARGIN, 0.5])
    assert head.unit(torch.tensor([20.0, 0.1])).tolist() == pytest.approx(
        [1.0 - START_MARGIN, 1.0 - START_MARGIN])


def test_the_squashed_entropy_estimate_adds_the_tanh_jacobian():
    from clae_sdk.steering.heads import TanhGaussianDistribution

    mean, log_std = torch.full((1, 2), 3.0), torch.full((1, 2), -12.0)
    dist = TanhGaussianDistribution(mean, log_std, LOW, HIGH)
    # a near-point mass at z = 3: H(z) + log(1 - tanh(3)^2), summed over both dimensions
    expected = Normal(mean, log_std.exp()).entropy().sum() + 2 * math.log(1 - math.tanh(3) ** 2)
    assert float(dist.entropy()) == pytest.approx(float(expected), rel=1e-4)
