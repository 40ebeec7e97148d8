"""A 15 s closed-loop episode with the C core in place of the torch models stays within
1 cm of the torch trajectory (1 env x 8 drones, noise off, in the bundle's behavior's
scenario: o_random for velocity, square_to_square for formation, cameras for stealth).

The torch side is the SDK's ClosedLoopMethod with the bundle's action_repeat (the actor
every K-th step, its params held in between); the C core does the same on its own tick,
its formation teammates from the neighbour table (with the P2P group ids), its cameras
from the world. Bundles: the shipped CLAE bundle of every behavior; for each behavior with a C
head that has no shipped CLAE bundle yet, a random bundle of the shipped layout and shapes
(error preserving; k = 32 and the velocity run file's action_repeat for layout-velocity-clae,
action_repeat 10 and k = 8 for
random-formation-errpres and random-stealth-errpres). The per-step comparison with ClosedLoopMethod
(test_fw_step.py) covers every bundle, the shipped multiplicative ones included.

Which episode: a contact (drone-drone, obstacle, wall or floor) turns float differences
of 1e-6 into centimetres, so the comparison is made on a contact-free torch episode. The
seed is the first of SEEDS whose torch episode has no contact, chosen the same way for
every bundle (a bundle whose torch episodes all have contacts fails, naming the seeds)."""

from __future__ import annotations

import pytest
import torch
from fw_bundles import SHIPPED, bundle_behavior
from fw_rollout import CSwarm, bundle_sim, reference_velocity, torch_loop

EPISODE_STEPS = 1500  # 15 s at 100 Hz
SEEDS = (5, 6, 7, 8, 9, 10, 11, 12)
TOLERANCE_M = 0.01
CONTACTS = ("new_drone_collision", "new_obstacle_collision", "new_wall_contact",
            "new_floor_contact")


@torch.no_grad()
def _torch_episode(bundle, seed: int) -> tuple[torch.Tensor, int]:
    """Positions [T, N, 3] of the torch closed loop and its number of new contacts."""
    sim = bundle_sim(bundle, seed)
    method, _, context = torch_loop(bundle, sim, seed)
    positions, contacts = [], 0
    for _ in range(EPISODE_STEPS):
        _, info = sim.step(method.actions(sim.obs, sim.state, context))
        contacts += sum(int(info[name].sum()) for name in CONTACTS)
        positions.append(sim.state.pos[0].clone())
    return torch.stack(positions), contacts


def contact_free_episode(bundle) -> tuple[int, torch.Tensor]:
    """The first seed of SEEDS whose torch episode has no contact, and its positions."""
    tried = {}
    for seed in SEEDS:
        positions, contacts = _torch_episode(bundle, seed)
        if contacts == 0:
            return seed, positions
        tried[seed] = contacts
    raise AssertionError(f"every torch episode has contacts (seed: contacts): {tried}")


@torch.no_grad()
def _c_positions(compiled, seed: int) -> torch.Tensor:
    sim = bundle_sim(compiled.bundle, seed)
    _, behavior, context = torch_loop(compiled.bundle, sim, seed)
    swarm = CSwarm(compiled.core, sim, context)
    repeat = compiled.bundle.steer.action_repeat
    positions, params = [], []
    for tick in range(EPISODE_STEPS):
        out = swarm.step(sim, reference_velocity(behavior, sim.state, context), tick)
        assert (out["flags"] & 0x0061 == 0).all()  # no invalid state, fallback or motors off
        assert (out["steered"] == int(tick % repeat == 0)).all()
        sim.step(torch.from_numpy(out["actions"]).unsqueeze(0))
        positions.append(sim.state.pos[0].clone())
        params.append(torch.from_numpy(out["params"]))
    params = torch.stack(params)
    print(f"\n{compiled.name}: edit params ranged {params.amin((0, 1)).numpy().round(3)} to "
          f"{params.amax((0, 1)).numpy().round(3)}")
    return torch.stack(positions)


# before a behavior's first bundle ships: a random one of the shipped layout
UNSHIPPED = {"velocity": "layout-velocity-clae", "formation": "random-formation-errpres",
             "stealth": "random-stealth-errpres"}
# the CLAE bundle of every behavior (the other shipped bundles, multiplicative, differ only
# in their edit form and follow the torch method step by step in test_fw_step.py)
CLAE_BUNDLES = {name: path for name, path in SHIPPED.items() if path.name == "clae"}
CLOSED_LOOP = list(CLAE_BUNDLES) + [
    name for behavior, name in UNSHIPPED.items()
    if behavior not in {bundle_behavior(p) for p in CLAE_BUNDLES.values()}]


@pytest.mark.parametrize("name", CLOSED_LOOP)
def test_closed_loop_episode_tracks_torch(compile_bundle, name):
    compiled = compile_bundle(name)
    seed, reference = contact_free_episode(compiled.bundle)
    flown = _c_positions(compiled, seed)
    deviation = (flown - reference).norm(dim=-1)
    travelled = (reference[-1] - reference[0]).norm(dim=-1)
    print(f"\n{name}: seed {seed}, actor every {compiled.bundle.steer.action_repeat} steps; "
          f"max deviation {deviation.max():.3g} m over {EPISODE_STEPS} steps, final "
          f"{deviation[-1].max():.3g} m; drones moved {travelled.min():.2f}-"
          f"{travelled.max():.2f} m")
    assert deviation.max() < TOLERANCE_M
