"""The identity basis: the no-SAE ablation edits the raw activation, per dimension."""

import pytest
import torch
from clae_sae_identity import IdentityBasis

from clae_sdk.edits import AffineEdit, EditTarget
from clae_sdk.errors import ClaeError
from clae_sdk.plugins import get_registry
from clae_sdk.sae.base import SAEConfig
from clae_sdk.sae.io import load_sae, save_sae


def test_registered_and_an_exact_identity(tmp_path):
    assert get_registry().get("sae_bases", "identity") is IdentityBasis
    basis = IdentityBasis(SAEConfig(d_in=30, d_sae=30))
    x = torch.randn(5, 8, 30)
    assert torch.equal(basis.encode(x), x) and torch.equal(basis.decode(x), x)
    save_sae(basis, tmp_path / "raw")
    again = load_sae(tmp_path / "raw")
    assert isinstance(again, IdentityBasis) and torch.equal(again(x), x)


def test_the_affine_edit_is_per_dimension_on_the_raw_activation():
    basis = IdentityBasis(SAEConfig(d_in=4, d_sae=4))
    x = torch.tensor([[1.0, -2.0, 3.0, 0.5]])
    m, c = torch.tensor([2.0, 1.0, 0.5, 1.0]), torch.tensor([0.1, 0.0, -0.1, 0.05])
    for splice in ("reconstruction", "error_preserving"):
        target = EditTarget(basis, latents=[0, 1, 2, 3], splice=splice)
        out = AffineEdit().apply(x, torch.cat([m, c])[None], target).x
        assert torch.allclose(out, m * x + c)


def test_nothing_is_learned():
    basis = IdentityBasis(SAEConfig(d_in=3, d_sae=3))
    out = basis.training_loss(torch.randn(16, 3))
    out["loss"].backward()
    assert float(out["loss"].detach()) == 0.0
    assert all(float(p.grad.abs().sum()) == 0.0 for p in basis.parameters())


def test_a_width_other_than_the_activation_is_refused():
    with pytest.raises(ClaeError, match="d_sae = d_in = 30"):
        IdentityBasis(SAEConfig(d_in=30, d_sae=120))
