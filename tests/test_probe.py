import pytest
import torch

from clae_sdk.errors import ClaeError
from clae_sdk.probe import ProbeResult, pearson, probe, split_stable_scores


def _planted(n_traj=50, steps=100, d=64, seed=0):
    g = torch.Generator().manual_seed(seed)
    n = n_traj * steps
    traj = torch.arange(n_traj).repeat_interleave(steps)
    y = torch.randn(n, generator=g)
    latents = torch.relu(torch.randn(n, d, generator=g))
    latents[:, 5] = torch.relu(y + 0.8 * torch.randn(n, generator=g))
    latents[:, 17] = torch.relu(-y + 0.8 * torch.randn(n, generator=g))
    # a decoy that tracks y strongly, but only on trajectories 0..9 (one split's worth)
    decoy = torch.where(traj % 5 == 0, 3 * y, torch.randn(n, generator=g))
    latents[:, 30] = torch.relu(decoy)
    return latents, y, traj


def test_pearson_matches_reference():
    a = torch.randn(200, 3)
    y = 2 * a[:, 1] + 0.1 * torch.randn(200)
    ref = torch.corrcoef(torch.stack([a[:, 0], a[:, 1], a[:, 2], y]))[-1, :3]
    assert torch.allclose(pearson(a, y).float(), ref, atol=1e-5)
    assert pearson(torch.ones(10, 1), torch.randn(10)).item() == 0.0


def test_finds_planted_latents_and_rejects_unstable_decoy():
    latents, y, traj = _planted()
    result = probe(latents, {"target": y}, traj, k=2)
    assert set(result.selected) == {5, 17}
    scores = split_stable_scores(latents, y, traj, n_splits=5)
    assert pearson(latents, y)[30].abs() > 0.25  # plain correlation would pick it up
    assert scores[30] < scores[5] / 2


def test_metrics_combine_and_result_roundtrips(tmp_path):
    latents, y, traj = _planted()
    other = latents[:, 40] + 0.1 * torch.randn(len(y))
    result = probe(latents, {"target": y, "other": other}, traj, k=3)
    assert set(result.selected) == {5, 17, 40}
    assert set(result.per_metric) == {"target", "other"}
    loaded = ProbeResult.load(result.save(tmp_path / "probe.json"))
    assert loaded == result


def test_bad_probe_inputs():
    latents, y, traj = _planted(n_traj=3)
    with pytest.raises(ClaeError, match="at least 5 trajectories, got 3"):
        probe(latents, {"y": y}, traj, k=2)
    with pytest.raises(ClaeError, match=r"k must be in \[1, 64\]"):
        probe(latents, {"y": y}, traj, k=0, n_splits=2)
