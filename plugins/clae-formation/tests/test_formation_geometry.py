"""Formation errors against hand-computed squares, lines and mixed-up groups."""

import math

import pytest
import torch
from clae_formation import group_error, neighbor_error, radial_error, shape_error
from clae_formation.geometry import per_robot, teammates

SIDE = 0.5
GROUPS = torch.tensor([0, 0, 0, 0, 1, 1, 1, 1])


def square(centre, side, z=1.0, turn=0.0):
    """[4, 3] corners of a square turned by ``turn`` rad."""
    corners = []
    for k in range(4):
        a = turn + math.pi / 4 + k * math.pi / 2
        r = side / math.sqrt(2.0)
        corners.append([centre[0] + r * math.cos(a), centre[1] + r * math.sin(a), z])
    return torch.tensor(corners)


def test_a_perfect_square_has_zero_error_at_any_height_and_turn():
    pos = torch.cat([square((1.0, 2.0), SIDE, z=1.0, turn=0.3),
                     square((-2.0, 0.5), SIDE, z=2.5, turn=-1.1)])[None]
    assert torch.allclose(group_error(pos, GROUPS, SIDE), torch.zeros(1, 2), atol=1e-6)
    assert torch.allclose(neighbor_error(pos, GROUPS, SIDE), torch.zeros(1, 8), atol=1e-6)
    assert torch.allclose(radial_error(pos, GROUPS, SIDE), torch.zeros(1, 8), atol=1e-6)
    assert torch.allclose(shape_error(pos, GROUPS, SIDE), torch.zeros(1, 8), atol=1e-6)


def test_a_square_twice_too_large():
    pos = torch.cat([square((0.0, 0.0), 2 * SIDE), square((3.0, 0.0), SIDE)])[None]
    r2 = math.sqrt(2.0)
    e_g = (4 * 0.5 + 2 * (r2 - r2 / 2)) / 6  # sides 1 vs 0.5, diagonals sqrt 2 vs sqrt 2 / 2
    assert group_error(pos, GROUPS, SIDE)[0].tolist() == pytest.approx([e_g, 0.0], abs=1e-6)
    e_nbr, e_rad = 0.5, r2 / 2 - r2 / 4
    assert neighbor_error(pos, GROUPS, SIDE)[0, :4].tolist() == pytest.approx([e_nbr] * 4)
    assert radial_error(pos, GROUPS, SIDE)[0, :4].tolist() == pytest.approx([e_rad] * 4)
    expected = 0.6 * e_g + 0.4 * (0.75 * e_nbr + 0.25 * e_rad)
    assert shape_error(pos, GROUPS, SIDE)[0, :4].tolist() == pytest.approx([expected] * 4)


def test_four_robots_in_a_line():
    line = torch.tensor([[0.0, 0.0, 1.0], [0.5, 0.0, 1.0], [1.0, 0.0, 1.0], [1.5, 0.0, 1.0]])
    pos = torch.cat([line, square((4.0, 4.0), SIDE)])[None]
    # sorted distances 0.5 0.5 0.5 1 1 1.5 against 0.5 0.5 0.5 0.5 0.707 0.707
    d = math.sqrt(2.0) / 2
    expected = (0.5 + (1 - d) + (1.5 - d)) / 6
    assert float(group_error(pos, GROUPS, SIDE)[0, 0]) == pytest.approx(expected, abs=1e-6)
    # end robots: nearest teammates at 0.5 and 1.0; middle ones at 0.5 and 0.5
    assert neighbor_error(pos, GROUPS, SIDE)[0, :4].tolist() == pytest.approx(
        [0.25, 0.0, 0.0, 0.25])


def test_interleaved_groups_and_per_robot_values():
    groups = torch.tensor([1, 0, 1, 0, 1, 0, 1, 0])
    a, b = square((0.0, 0.0), SIDE), square((3.0, 3.0), 2 * SIDE)
    pos = torch.empty(1, 8, 3)
    pos[0, groups == 1], pos[0, groups == 0] = a, b
    err = group_error(pos, groups, SIDE)  # groups in id order: 0 (the large one), 1
    assert err[0, 1] == pytest.approx(0.0, abs=1e-6) and err[0, 0] > 0.5
    robot = per_robot(err, groups)[0]
    assert torch.equal(robot[groups == 0], err[0, 0].expand(4))
    assert torch.equal(robot[groups == 1], err[0, 1].expand(4))
    index, dist = teammates(pos, groups)
    assert bool((groups[index[0]] == groups[:, None]).all())  # teammates only
    assert bool((dist[0, :, :-1] <= dist[0, :, 1:]).all())  # nearest first


def test_groups_of_the_wrong_size_are_refused():
    with pytest.raises(ValueError, match="4 robots each"):
        group_error(torch.zeros(1, 6, 3), torch.tensor([0, 0, 0, 1, 1, 1]), SIDE)
