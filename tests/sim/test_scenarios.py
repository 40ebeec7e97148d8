"""The shipped scenarios: grid placement, squares, cameras, registration."""

import itertools

import torch
from clae_scenarios import Cameras, ORandom, RandomToSquare, SquareToSquare

from clae_sdk.sim.layout import cell_centres
from clae_sdk.sim.scenario import get_scenario

ARM = 0.04596


def sample(scenario, num_envs=6, num_drones=8, seed=0):
    return scenario.sample(torch.Generator().manual_seed(seed), num_envs, num_drones)


def cell_index(xy: torch.Tensor) -> torch.Tensor:
    """Index of the grid cell containing each xy point."""
    d = (xy.unsqueeze(-2) - cell_centres()).norm(dim=-1)
    return d.argmin(-1)


def test_registered_scenarios():
    for name, cls in [("o_random", ORandom), ("square_to_square", SquareToSquare),
                      ("random_to_square", RandomToSquare), ("cameras", Cameras)]:
        assert isinstance(get_scenario(name), cls) and cls.name == name


def test_o_random_uses_distinct_cells():
    world = sample(ORandom())
    assert world.obstacles.shape == (6, 12, 2) and world.obstacle_radius == 0.3
    centres = cell_centres()
    for e in range(6):
        cells = torch.cat([cell_index(world.obstacles[e]), cell_index(world.starts[e, :, :2]),
                           cell_index(world.goals[e, :, :2])])
        assert len(set(cells.tolist())) == 12 + 16  # all distinct
        for points in (world.obstacles[e], world.starts[e, :, :2], world.goals[e, :, :2]):
            assert torch.allclose(points, centres[cell_index(points)])  # at cell centres
    z = torch.cat([world.starts[..., 2], world.goals[..., 2]])
    assert bool(((z >= 1) & (z <= 3)).all())


def _is_square(points: torch.Tensor, side: float = 0.5) -> bool:
    d = sorted(float((a - b).norm()) for a, b in itertools.combinations(points, 2))
    return all(abs(x - side) < 1e-5 for x in d[:4]) and all(
        abs(x - side * 2 ** 0.5) < 1e-5 for x in d[4:])


def test_square_scenarios_form_squares_in_free_space():
    for scenario in (SquareToSquare(), RandomToSquare()):
        world = sample(scenario)
        assert world.groups.tolist() == [0, 0, 0, 0, 1, 1, 1, 1]
        for e in range(6):
            for g in range(2):
                goal = world.goals[e, 4 * g:4 * g + 4]
                assert _is_square(goal) and float(goal[:, 2].std()) == 0.0
                if isinstance(scenario, SquareToSquare):
                    assert _is_square(world.starts[e, 4 * g:4 * g + 4])
            for points in (world.starts[e], world.goals[e]):
                gap = (points[:, None, :2] - world.obstacles[e][None]).norm(dim=-1).min()
                assert gap > ARM + world.obstacle_radius  # no drone starts in contact


def test_cameras_layout():
    world = sample(Cameras(), num_envs=2)
    assert world.cameras.shape == (2, 3, 4) and world.camera_radius == 2.5
    assert torch.allclose(world.cameras[..., 2:].norm(dim=-1), torch.ones(2, 3))
    assert world.obstacles.shape == (2, 12, 2)


def test_same_generator_seed_gives_same_world():
    a, b = sample(ORandom(), seed=4), sample(ORandom(), seed=4)
    assert torch.equal(a.obstacles, b.obstacles) and torch.equal(a.goals, b.goals)
    assert not torch.equal(a.obstacles, sample(ORandom(), seed=5).obstacles)
