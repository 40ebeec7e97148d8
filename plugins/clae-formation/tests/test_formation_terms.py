"""The formation reward term, probe metrics and group bookkeeping, by hand."""

from types import SimpleNamespace

import pytest
import torch
from clae_formation.geometry import group_error, members, square_targets, teammates
from clae_formation.probes import PROBES, probe_metrics
from clae_formation.terms import FormationShape, combine_shape, shape_error

GROUPS = torch.tensor([0, 0, 0, 0, 1, 1, 1, 1])


def _line_and_square():
    line = [[0.0, 0.0, 1.0], [0.5, 0.0, 1.0], [1.0, 0.0, 1.0], [1.5, 0.0, 1.0]]
    square = [[4.0, 4.0, 1.0], [4.5, 4.0, 1.0], [4.5, 4.5, 1.0], [4.0, 4.5, 1.0]]
    return torch.tensor([line + square])


def test_the_shape_term_uses_its_own_weights():
    from clae_formation.geometry import group_error_per_robot, neighbor_error, radial_error

    pos = _line_and_square()
    parts = (group_error_per_robot(pos, GROUPS, 0.5), neighbor_error(pos, GROUPS, 0.5),
             radial_error(pos, GROUPS, 0.5))
    alpha, beta = (0.3, 0.7), (0.1, 0.9)
    expected = alpha[0] * parts[0] + alpha[1] * (beta[0] * parts[1] + beta[1] * parts[2])
    assert torch.allclose(shape_error(pos, GROUPS, 0.5, alpha, beta), expected)
    assert torch.allclose(combine_shape(*parts, alpha, beta), expected)
    term = FormationShape(alpha=alpha, beta=beta)
    reward = term.compute(SimpleNamespace(pos=pos), SimpleNamespace(groups=GROUPS, side=0.5))
    assert torch.allclose(reward, -expected) and bool((reward[0, :4] < 0).all())


def test_the_group_error_ignores_height_and_is_exact_in_float64():
    pos = _line_and_square().double()
    pos[0, 4:, 2] = torch.tensor([1.0, 2.0, 3.0, 4.0], dtype=torch.float64)  # heights differ
    error = group_error(pos, GROUPS, 0.5)
    assert error.dtype == torch.float64 and float(error[0, 1]) < 1e-12
    assert square_targets(0.5).tolist() == pytest.approx([0.5] * 4 + [0.5 * 2 ** 0.5] * 2)
    assert square_targets(0.5).dtype == torch.float32


def test_members_lists_each_group_in_robot_order_and_names_wrong_sizes():
    assert members(torch.tensor([1, 0, 1, 0, 0, 1, 1, 0])).tolist() == [[1, 3, 4, 7],
                                                                         [0, 2, 5, 6]]
    with pytest.raises(ValueError, match=r"got sizes \{0: 3, 1: 5\}"):
        members(torch.tensor([0, 0, 0, 1, 1, 1, 1, 1]))


def test_teammates_are_of_the_robot_s_own_group_even_when_others_are_nearer():
    groups = torch.tensor([0, 1, 0, 1, 0, 1, 0, 1])
    x = torch.tensor([0.0, 0.1, 1.0, 1.1, 2.0, 2.1, 3.0, 3.1])
    pos = torch.stack([x, torch.zeros(8), torch.ones(8)], -1)[None]
    index, dist = teammates(pos, groups)
    assert index[0, 0].tolist() == [2, 4, 6]
    assert dist[0, 0].tolist() == pytest.approx([1.0, 2.0, 3.0])
    assert index[0, 1].tolist() == [3, 5, 7]


def test_the_probe_metrics_are_the_record_columns_they_name():
    metrics = probe_metrics()
    assert [(m.name, m.columns, text) for m, text in metrics] == [
        (name, (column,), text) for name, (column, text) in PROBES.items()]
    record = {"group_error": torch.tensor([0.5]), "teammate_spacing": torch.tensor([0.25])}
    assert [m.compute(record).tolist() for m, _ in metrics] == [[0.5], [0.25]]


def test_the_formation_errors_are_the_record_columns_means():
    from clae_formation.metrics import formation_errors

    record = {"group_error": torch.tensor([0.1, 0.3]), "neighbor_error": torch.tensor([0.0, 1.0]),
              "radial_error": torch.tensor([0.5, 0.5]), "shape_error": torch.tensor([2.0, 4.0])}
    assert formation_errors(record) == pytest.approx({
        "formation_error": 0.2, "neighbor_error": 0.5, "radial_error": 0.5,
        "shape_error": 3.0})
