"""The linear-probe baseline: ridge fit, minimum-norm perturbation, clipping, files."""

import pytest
import torch

from clae_sdk.dataset import ActivationDataset
from clae_sdk.errors import ClaeError
from clae_sdk.linear_probe import (
    LinearProbe,
    ProbeTarget,
    fit_dataset_probe,
    fit_linear_probe,
)


def planted(n=4000, d=30, m=3, noise=0.0, seed=0):
    g = torch.Generator().manual_seed(seed)
    w = torch.randn(m, d, generator=g)
    b = torch.randn(m, generator=g)
    x = torch.randn(n, d, generator=g)
    y = x @ w.T + b + noise * torch.randn(n, m, generator=g)
    return x, y, w, b


def test_fit_recovers_a_planted_linear_relation():
    x, y, w, b = planted()
    probe = fit_linear_probe(x, y, ridge=0.0)
    assert torch.allclose(probe.weight, w.double(), atol=1e-5)
    assert torch.allclose(probe.bias, b.double(), atol=1e-5)
    assert min(probe.metadata["r2"]) > 0.999999
    noisy = fit_linear_probe(*planted(noise=0.1)[:2])  # default ridge, noisy targets
    assert torch.allclose(noisy.weight, w.double(), atol=0.02)


def test_ridge_shrinks_the_weights():
    x, y, _, _ = planted()
    assert fit_linear_probe(x, y, ridge=10.0).weight.norm() < fit_linear_probe(x, y).weight.norm()


def test_perturbation_moves_the_reading_to_the_target_or_has_norm_eta():
    x, y, _, _ = planted(n=64)
    probe = fit_linear_probe(x, y)
    target = y + torch.randn(y.shape, generator=torch.Generator().manual_seed(1))
    u = probe.perturbation(x, target, eta=None)
    assert u.dtype == x.dtype and u.shape == x.shape
    assert torch.allclose(probe.read(x + u), target.double(), atol=1e-4)
    # minimum norm: u lies in the row space of W (orthogonal to W's null space)
    null = torch.linalg.svd(probe.weight).Vh[3:]
    assert torch.allclose(u.double() @ null.T, torch.zeros(64, 27, dtype=torch.float64),
                          atol=1e-5)
    norms = u.norm(dim=-1)
    eta = float(norms.median())
    clipped = probe.perturbation(x, target, eta=eta)
    big = norms > eta
    assert torch.allclose(clipped[big].norm(dim=-1), torch.full((int(big.sum()),), eta),
                          atol=1e-5)
    assert torch.equal(clipped[~big], u[~big])
    assert torch.equal(probe.perturbation(x, target, eta=0.0), torch.zeros_like(x))
    with pytest.raises(ClaeError, match="30-d activations"):
        probe.perturbation(x[:, :5], target)


def test_save_load_round_trip_and_errors(tmp_path):
    x, y, _, _ = planted(n=200)
    probe = fit_linear_probe(x, y, ProbeTarget("velocity", "reference_velocity"), ridge=0.01)
    probe.save(tmp_path / "lp")
    back = LinearProbe.load(tmp_path / "lp")
    assert torch.equal(back.weight, probe.weight) and torch.equal(back.bias, probe.bias)
    assert back.target == probe.target and back.ridge == 0.01
    assert back.metadata["rows"] == 200
    with pytest.raises(ClaeError, match="file not found"):
        LinearProbe.load(tmp_path / "missing")


def test_dataset_fit_reads_the_named_column():
    x, y, w, _ = planted(n=500)
    data = ActivationDataset(x, torch.arange(500), {"velocity": y}, {"point": "fused"})
    probe = fit_dataset_probe(data)
    assert torch.allclose(probe.weight, w.double(), atol=1e-2)  # ridge 1e-3 shrinks a little
    assert probe.metadata["point"] == "fused"
    with pytest.raises(ClaeError, match="no column 'speed'; columns: velocity"):
        fit_dataset_probe(data, ProbeTarget("speed", "reference_speed"))
    with pytest.raises(ClaeError, match="COLUMN:TARGET"):
        ProbeTarget.parse("velocity")
    assert ProbeTarget.parse("a:b") == ProbeTarget("a", "b")
