import pytest
import torch

from clae_sdk.edits import AffineEdit, EditTarget, MultiplicativeEdit
from clae_sdk.errors import ClaeError
from clae_sdk.sae.standard import StandardSAE, StandardSAEConfig


@pytest.fixture
def sae():
    torch.manual_seed(0)
    basis = StandardSAE(StandardSAEConfig(d_in=30, d_sae=64))
    with torch.no_grad():
        basis.b_enc.fill_(0.05)
    return basis


def test_affine_identity_equals_reconstruction_exactly(sae):
    x = torch.randn(7, 8, 30)
    target = EditTarget(sae, [3, 10, 20])
    form = AffineEdit()
    out = form.apply(x, form.identity(3).expand(7, 8, 6), target)
    assert torch.equal(out.x, sae(x))
    assert int(out.dropped) == 0


def test_error_preserving_splice_returns_x_exactly(sae):
    x = torch.randn(7, 8, 30)
    target = EditTarget(sae, [3, 10, 20], splice="error_preserving")
    form = AffineEdit()
    assert torch.equal(form.apply(x, form.identity(3).expand(7, 8, 6), target).x, x)


def test_affine_changes_only_selected_latents(sae):
    x = torch.randn(5, 30)
    target = EditTarget(sae, [1, 2])
    params = torch.tensor([2.0, 3.0, 0.05, -0.05]).expand(5, 4)
    latents = sae.encode(x)
    expected = latents.clone()
    expected[:, 1] = 2 * latents[:, 1] + 0.05
    expected[:, 2] = 3 * latents[:, 2] - 0.05
    assert torch.allclose(AffineEdit().apply(x, params, target).x, sae.decode(expected))


def test_error_preserving_splice_adds_only_the_edit_s_change_to_x(sae):
    x = torch.randn(5, 30)
    target = EditTarget(sae, [1, 2], splice="error_preserving")
    params = torch.tensor([2.0, 3.0, 0.05, -0.05]).expand(5, 4)
    latents = sae.encode(x)
    # x' = x + D(l') - D(l) = x + sum_j (l'_j - l_j) W_dec[j] (the decoder bias cancels)
    change = (latents[:, 1:2] + 0.05) * sae.W_dec[1] + (2 * latents[:, 2:3] - 0.05) * sae.W_dec[2]
    out = AffineEdit().apply(x, params, target).x
    assert torch.allclose(out, x + change, atol=1e-6)
    assert not torch.allclose(out, x, atol=1e-3)


def test_params_are_clamped_to_bounds(sae):
    x = torch.randn(4, 30)
    target = EditTarget(sae, [0])
    big = AffineEdit().apply(x, torch.tensor([[100.0, 5.0]]).expand(4, 2), target).x
    edge = AffineEdit().apply(x, torch.tensor([[10.0, 0.1]]).expand(4, 2), target).x
    assert torch.equal(big, edge)
    custom = AffineEdit(gain=(0.9, 1.1), offset=(0.0, 0.0))
    assert torch.equal(custom.apply(x, torch.tensor([[5.0, 1.0]]).expand(4, 2), target).x,
                       AffineEdit().apply(x, torch.tensor([[1.1, 0.0]]).expand(4, 2), target).x)


def test_params_below_the_box_are_raised_to_its_low_bounds(sae):
    x = torch.randn(4, 30)
    target = EditTarget(sae, [0, 3])
    low = AffineEdit().apply(x, torch.tensor([[0.1, -3.0, -1.0, -0.5]]).expand(4, 4), target).x
    edge = AffineEdit().apply(x, torch.tensor([[0.5, 0.5, -0.1, -0.1]]).expand(4, 4), target).x
    assert torch.equal(low, edge)


def test_latent_ids_are_long_whatever_they_are_given_as(sae):
    target = EditTarget(sae, [3.0, 10.0])
    assert target.latents.dtype == torch.long and target.latents.tolist() == [3, 10]


def test_a_target_without_an_sae_keeps_its_latents_unchecked():
    target = EditTarget(None, [100, 200])  # a raw edit: indices of the activation itself
    assert target.latents.tolist() == [100, 200]
    with pytest.raises(ClaeError, match="needs an SAE basis"):
        AffineEdit().apply(torch.randn(2, 30), torch.ones(2, 4), target)


def test_non_finite_params_drop_the_edit_for_that_robot_only(sae):
    x = torch.randn(3, 4, 30)
    target = EditTarget(sae, [5, 6])
    params = torch.full((3, 4, 4), 2.0)
    params[0, 1, 0] = float("nan")
    params[2, 3, 3] = float("inf")
    out = AffineEdit().apply(x, params, target)
    assert int(out.dropped) == 2
    assert torch.equal(out.x[0, 1], x[0, 1]) and torch.equal(out.x[2, 3], x[2, 3])
    assert out.x.isfinite().all()
    assert not torch.allclose(out.x[1, 1], x[1, 1])


def test_multiplicative_is_affine_without_offset(sae):
    x = torch.randn(6, 30)
    target = EditTarget(sae, [7, 8, 9])
    gains = torch.tensor([0.5, 4.0, 9.0]).expand(6, 3)
    affine = torch.cat([gains, torch.zeros(6, 3)], -1)
    assert torch.allclose(MultiplicativeEdit().apply(x, gains, target).x,
                          AffineEdit().apply(x, affine, target).x)


def test_bad_inputs_are_named(sae):
    with pytest.raises(ClaeError, match="latent index 64 out of range"):
        EditTarget(sae, [64])
    with pytest.raises(ClaeError, match="splice must be one of"):
        EditTarget(sae, [1], splice="bogus")
    with pytest.raises(ClaeError, match="takes 4 parameters for 2 latents, got 3"):
        AffineEdit().apply(torch.randn(2, 30), torch.ones(2, 3), EditTarget(sae, [1, 2]))
