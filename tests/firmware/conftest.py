"""Fixtures of the firmware tests: bundles, their cores compiled for the host, recordings.

Every test runs over the shipped base policy, every shipped steering bundle
(``clae_sdk/artifacts/**/steer/actor``, at any depth) and random bundles built here: the
shipped velocity bundles' layout and shapes (``layout-*``) and others that exercise each
edit form, splice, head and behavior (formation, stealth), so the C-vs-torch comparison
runs before any steering policy ships.

These tests compare the C code with the SDK's torch code; they are not the net for the
torch code itself. Each torch function they exercise also has a fast test against
hand-computed values (firmware/README.md, "Tests and cost"; the mutation score in
docs/benchmarks.md is measured without this directory).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import torch
from fw_bundles import ALL, LAYOUT, RANDOM, SHIPPED, STEERING, random_bundle, shipped_layout

from clae_sdk.export import FirmwareBundle, export_firmware, load_bundle
from clae_sdk.export.host import HostCore, build_host
from clae_sdk.policies.checkpoint import SHIPPED_DIR


@dataclass
class Compiled:
    """A bundle, its torch models and its C core."""

    name: str
    path: Path
    bundle: FirmwareBundle
    core: HostCore


def _bundle_path(name: str, tmp: Path) -> Path:
    if name == "shipped-base_policy":
        return SHIPPED_DIR
    if name in SHIPPED:
        return SHIPPED[name]
    if name in LAYOUT:
        return shipped_layout(tmp / "artifacts")[name]
    return random_bundle(tmp / "bundle", **RANDOM[name])


@pytest.fixture(scope="session")
def compile_bundle(tmp_path_factory):
    """``compile_bundle(name)``: the bundle exported and built once per session."""
    cache: dict[str, Compiled] = {}

    def get(name: str) -> Compiled:
        if name not in cache:
            tmp = tmp_path_factory.mktemp(name.replace("/", "-"))
            path = _bundle_path(name, tmp)
            export_firmware(path, tmp / "weights")
            core = HostCore(build_host(tmp / "weights", tmp / "build"))
            cache[name] = Compiled(name, path, load_bundle(path), core)
        return cache[name]

    return get


@pytest.fixture(scope="session", params=ALL)
def compiled(request, compile_bundle) -> Compiled:
    return compile_bundle(request.param)


@pytest.fixture(scope="session", params=STEERING)
def steering(request, compile_bundle) -> Compiled:
    return compile_bundle(request.param)


@dataclass
class Recording:
    """A base-policy rollout of the simulator (noise off): states, observations, v*."""

    obs: torch.Tensor        # [T, E, N, 40]
    pos: torch.Tensor        # [T, E, N, 3]
    vel: torch.Tensor
    rot: torch.Tensor        # [T, E, N, 3, 3]
    omega: torch.Tensor
    goals: torch.Tensor      # [E, N, 3]
    obstacles: torch.Tensor  # [E, O, 2]
    radius: float
    v_ref: torch.Tensor      # [T, E, N, 3]


@pytest.fixture(scope="session")
def recording() -> Recording:
    from clae_sdk.behavior import behavior_generator, reset_behavior
    from clae_sdk.plugins import get
    from clae_sdk.policies.checkpoint import load_policy
    from clae_sdk.sim.core import Simulator

    policy = load_policy(SHIPPED_DIR)
    behavior = get("behaviors", "velocity")
    sim = Simulator(4, 8, "o_random", noise=False, seed=11)
    context = reset_behavior(behavior, sim.state, sim.world, behavior_generator(11))
    rows: dict[str, list[torch.Tensor]] = {k: [] for k in
                                           ("obs", "pos", "vel", "rot", "omega", "v_ref")}
    for _ in range(160):
        state = sim.state
        for name in ("pos", "vel", "rot", "omega"):
            rows[name].append(getattr(state, name).clone())
        rows["obs"].append(sim.obs.clone())
        rows["v_ref"].append(behavior.reference_velocity(state, context).clone())
        with torch.no_grad():
            sim.step(policy(sim.obs))
    state = sim.state
    return Recording(**{k: torch.stack(v) for k, v in rows.items()}, goals=state.goals.clone(),
                     obstacles=state.obstacles.clone(), radius=float(state.obstacle_radius))


@pytest.fixture
def base(compile_bundle):
    """The shipped base-policy core, 2 robots, one obstacle at (2, 0) of 0.3 m."""
    core = compile_bundle("shipped-base_policy").core
    core.swarm_reset(2)
    core.set_obstacles(np.array([[2.0, 0.0]]), 1, 0.3)
    return core


@pytest.fixture
def steered(compile_bundle):
    """A random velocity bundle whose affine Beta actor acts every step, set up as ``base``."""
    compiled = compile_bundle("random-affine-beta")
    compiled.core.swarm_reset(2)
    compiled.core.set_obstacles(np.array([[2.0, 0.0]]), 1, 0.3)
    return compiled
