"""The fixed_scalar edit form: registered, x' = x + alpha d_j with a unit direction."""

import torch
from clae_baselines import FixedScalarEdit

from clae_sdk.edits import EditTarget
from clae_sdk.plugins import get_registry
from clae_sdk.sae import StandardSAE, StandardSAEConfig


def make_sae():
    torch.manual_seed(0)
    sae = StandardSAE(StandardSAEConfig(d_in=30, d_sae=40))
    with torch.no_grad():
        sae.W_dec.mul_(torch.linspace(0.5, 3.0, 40)[:, None])  # rows of unequal norm
    return sae


def test_registered_with_no_parameters():
    form = get_registry().get("edit_forms", "fixed_scalar")
    assert isinstance(form, FixedScalarEdit) and form.alpha == 0.0
    assert form.num_params(3) == 0 and form.identity(3).numel() == 0


def test_steps_along_the_unit_decoder_direction_of_the_first_latent():
    sae = make_sae()
    x = torch.randn(2, 8, 30)
    target = EditTarget(sae, [7, 2])
    form = FixedScalarEdit(alpha=0.5)
    out = form.apply(x, torch.zeros(2, 8, 0), target).x
    d = sae.W_dec[7].detach()
    assert torch.allclose(out - x, (0.5 * d / d.norm()).expand_as(x), atol=1e-6)
    assert torch.allclose(form.direction(target).norm(), torch.tensor(1.0))
    raw = FixedScalarEdit(alpha=1.0, latent=2, normalize=False)
    assert torch.allclose(raw.apply(x, torch.zeros(2, 8, 0), target).x - x,
                          sae.W_dec[2].detach().expand_as(x), atol=1e-6)
    assert torch.equal(FixedScalarEdit().apply(x, torch.zeros(2, 8, 0), target).x, x)
