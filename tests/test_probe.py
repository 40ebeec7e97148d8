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


def test_per_metric_takes_each_metrics_best_in_turn():
    from clae_sdk.probe import per_metric_top

    scores = {"a": torch.tensor([0.9, 0.8, 0.1, 0.0, 0.7]),
              "b": torch.tensor([0.85, 0.0, 0.2, 0.6, 0.1])}
    assert per_metric_top(scores, 4) == [0, 3, 1, 2]  # a's 0, b's 0 taken: b's next is 3
    g = torch.Generator().manual_seed(1)
    n_traj, steps = 40, 50
    traj = torch.arange(n_traj).repeat_interleave(steps)
    x, y = torch.randn(n_traj * steps, generator=g), torch.randn(n_traj * steps, generator=g)
    latents = torch.relu(torch.randn(n_traj * steps, 12, generator=g))
    latents[:, 2], latents[:, 4] = torch.relu(x), torch.relu(2 * x)  # both track x strongly
    latents[:, 9] = torch.relu(y + 2.0 * torch.randn(len(y), generator=g))  # y, weakly
    mean = probe(latents, {"x": x, "y": y}, traj, k=2)
    split = probe(latents, {"x": x, "y": y}, traj, k=2, combine="per_metric")
    assert sorted(mean.selected) == [2, 4]  # the averaged score leaves y without a latent
    assert split.selected[1] == 9 and split.combine == "per_metric"
    with pytest.raises(ClaeError, match="combine must be one of mean, per_metric"):
        probe(latents, {"x": x}, traj, k=2, combine="best")


def test_pearson_of_small_values_is_scale_free():
    a = torch.randn(200, 3, dtype=torch.float64)
    y = 2 * a[:, 1] + 0.1 * torch.randn(200, dtype=torch.float64)
    # activations and metrics of 1e-4 scale: the norms' product is far below 1
    assert torch.allclose(pearson(a * 1e-4, y * 1e-4), pearson(a, y), atol=1e-9)


def test_split_stable_score_by_hand():
    # 2 splits of 2 trajectories each; latent 0 tracks y on split 0 only, latent 1 always
    traj = torch.tensor([0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 3, 3])
    y = torch.tensor([1.0, 2.0, 3.0, 3.0, 1.0, 2.0, 1.0, 2.0, 3.0, 2.0, 3.0, 1.0])
    latents = torch.stack([torch.where(traj % 2 == 0, y, torch.tensor([5.0, 1, 3] * 4)),
                           2 * y], 1)
    rho = [pearson(latents[traj % 2 == s], y[traj % 2 == s]).abs() for s in (0, 1)]
    rho = torch.stack(rho)
    by_hand = rho.mean(0) - ((rho - rho.mean(0)) ** 2).mean(0).sqrt()  # population std
    scores = split_stable_scores(latents, y, traj, n_splits=2)
    assert torch.allclose(scores, by_hand.float())
    assert float(scores[1]) == pytest.approx(1.0) and float(scores[0]) < 0.9


def test_exactly_as_many_trajectories_as_splits_is_enough():
    from clae_sdk.probe import split_ids

    assert split_ids(torch.tensor([4, 4, 7, 9, 9]), 3).tolist() == [0, 0, 1, 2, 2]


def test_every_k_from_1_to_the_latent_count_is_accepted_and_recorded(tmp_path):
    latents, y, traj = _planted(d=40)  # 5000 steps x 40 latents
    for k in (1, 40):
        result = probe(latents, {"target": y}, traj, k=k, n_splits=4)
        assert len(result.selected) == k and result.k == k and result.n_splits == 4
        assert result.scores == pytest.approx(
            split_stable_scores(latents, y, traj, n_splits=4).tolist())
    text = result.save(tmp_path / "p.json").read_text()
    assert text.startswith('{\n  "selected": [') and text.endswith("}\n")  # readable, diffable


def test_per_metric_stops_at_k_and_at_the_last_latent():
    from clae_sdk.probe import per_metric_top

    scores = {"a": torch.tensor([0.9, 0.8, 0.1]), "b": torch.tensor([0.1, 0.8, 0.9])}
    assert per_metric_top(scores, 3) == [0, 2, 1]  # every latent, none twice, no None
    assert per_metric_top(scores, 1) == [0]


def test_a_column_metric_is_named_and_reads_its_column():
    from clae_sdk.probe import ColumnMetric

    metric = ColumnMetric("square_error", "group_error")
    assert metric.name == "square_error" and metric.columns == ("group_error",)
    values = metric.compute({"group_error": torch.tensor([1, 2])})
    assert values.dtype == torch.float32 and values.tolist() == [1.0, 2.0]


def _dataset(columns):
    from clae_sdk.dataset import ActivationDataset

    latents, y, traj = _planted(n_traj=10, steps=20, d=40)
    return ActivationDataset(latents, traj, columns={k: v(y) for k, v in columns.items()}), y


def test_metric_values_prefer_a_registered_metric_and_fall_back_to_a_column():
    from clae_sdk.probe import metric_values

    data, y = _dataset({"velocity": lambda y: torch.stack([y, 2 * y, 0 * y], 1),
                        "my_column": lambda y: y.reshape(-1, 1).double()})
    speed = metric_values(data, "speed")  # velocity's registered metric: |v|
    assert speed.dtype == torch.float32
    assert torch.allclose(speed, data.columns["velocity"].norm(dim=-1))
    column = metric_values(data, "my_column")
    assert column.dtype == torch.float32 and column.shape == y.shape
    assert torch.allclose(column, y)
    with pytest.raises(ClaeError, match="--metric 'nosuch': not a probe metric.*my_column"):
        metric_values(data, "nosuch")
    with pytest.raises(ClaeError, match="accepted: .*speed.*velocity_x"):  # the registered too
        metric_values(data, "nosuch")
    bare, _ = _dataset({})
    with pytest.raises(ClaeError, match="--probe-metric 'speed' reads columns velocity"):
        metric_values(bare, "speed", option="--probe-metric")


def test_probe_dataset_probes_the_sae_latents_of_the_activations():
    from clae_sdk.probe import probe_dataset
    from clae_sdk.sae.standard import StandardSAE, StandardSAEConfig

    data, y = _dataset({"target": lambda y: y})
    torch.manual_seed(0)
    sae = StandardSAE(StandardSAEConfig(d_in=40, d_sae=10))
    result = probe_dataset(data, sae, ["target"], k=3, n_splits=2, combine="per_metric")
    expected = probe(sae.encode(data.activations).detach(), {"target": y}, data.traj_id, k=3,
                     n_splits=2, combine="per_metric")
    assert result == expected and result.combine == "per_metric" and result.n_splits == 2
    assert probe_dataset(data, sae, ["target"], k=3, n_splits=2).combine == "mean"
    with pytest.raises(ClaeError, match="^--metric 'nosuch'"):
        probe_dataset(data, sae, ["nosuch"], k=3, n_splits=2)
    with pytest.raises(ClaeError, match="^--probe-metric 'nosuch'"):
        probe_dataset(data, sae, ["nosuch"], k=3, n_splits=2, option="--probe-metric")


def test_k_may_exceed_the_number_of_rows():
    latents = torch.rand(10, 40)
    result = probe(latents, {"y": torch.rand(10)}, torch.arange(10), k=40, n_splits=2)
    assert sorted(result.selected) == list(range(40))
