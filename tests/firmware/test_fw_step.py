"""The full C step (observation assembly, base policy, SAE, steering, edit) along
simulator rollouts, against the simulator's observations and the SDK's closed loop."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import torch
from fw_reference import POINT, TOL, max_err
from fw_rollout import CSwarm, bundle_sim, new_sim, reference_velocity, torch_loop

STEPS = 250
# The actor standardises its inputs by running variances as small as 1e-4 (a std of
# 0.01), which multiplies the float32 rounding of its inputs about 100-fold, once per such
# input (the shipped velocity actor has 18 of its 57 under 1e-3; measured up to 9.7e-5):
# its params get a looser bound, and so do the thrusts they edit (measured up to 2.0e-5;
# the other quantities, and every unsteered step elsewhere, keep TOL).
PARAMS_TOL = 2e-4
THRUSTS_TOL = 5e-5
# The core refuses a body rate beyond the Crazyflie's gyro range (CLAE_RATE_MAX, 35 rad/s:
# CLAE_FLAG_STATE_INVALID | CLAE_FLAG_RATE_RANGE, motors off; firmware/README.md, "Bad
# data"). The simulator's wall and drone contacts kick the rates up to 20 pi rad/s, which
# no Crazyflie can measure: those robot-steps are checked for the refusal instead, and the
# robot's steering memory is then set to ClosedLoopMethod's, so that its later steps are
# compared as before.
RATE_MAX = 35.0
STATE_INVALID, RATE_RANGE = 0x0001, 0x2000
MIN_COMPARED = 0.1  # of the robot-steps


def test_unsteered_step_is_the_base_policy(compiled):
    sim = new_sim(seed=21)
    swarm = CSwarm(compiled.core, sim)
    errors = defaultdict(float)
    for tick in range(STEPS):
        out = swarm.step(sim, None, tick, steer=False)
        with torch.no_grad():
            fused, actions = POINT.read(compiled.bundle.policy, sim.obs), compiled.bundle.policy(
                sim.obs)
        for name, c, t in (("obs", out["obs"], sim.obs[0]), ("fused", out["fused"], fused[0]),
                           ("edited", out["edited"], fused[0]),
                           ("thrusts", out["actions"], actions[0])):
            errors[name] = max(errors[name], max_err(c, t))
        sim.step(actions)
    print(f"\n{compiled.name}: {dict(errors)}")
    assert max(errors.values()) < TOL


def test_steered_step_follows_the_closed_loop_method(steering):
    """Step by step against ClosedLoopMethod: the actor runs on the same ticks (every
    action_repeat-th step) on the same observation, its params are held in between, and
    faded near cylinders if the bundle's run was. In the bundle's behavior's scenario: the
    head from the neighbour table with groups (formation, square_to_square) or from the
    world's cameras (stealth, cameras)."""
    bundle = steering.bundle
    sim = bundle_sim(bundle, seed=3)
    method, behavior, context = torch_loop(bundle, sim, seed=3)
    swarm = CSwarm(steering.core, sim, context)
    head, k = behavior.head_dim, len(bundle.steer.latents)
    repeat = bundle.steer.action_repeat
    assert steering.core.dims["action_repeat"] == repeat
    errors = defaultdict(float)
    faded = 0  # robot-steps flown with a partly or wholly faded edit
    refusals = 0  # robot-steps refused by the core's rate check
    for tick in range(STEPS):
        state, obs = sim.state, sim.obs
        v_ref = reference_velocity(behavior, state, context)
        out = swarm.step(sim, v_ref, tick)
        with torch.no_grad():
            steer_obs = method.observation(state, obs, context, method.params)[0]
            fused = POINT.read(bundle.policy, obs)[0]
            actions = method.actions(obs, state, context)  # acts when tick % repeat == 0
            held = method.held[0]
        refused = (out["flags"] & STATE_INVALID) != 0
        assert (refused == (state.omega[0].abs() > RATE_MAX).any(-1).numpy()).all()
        assert (out["flags"][refused] == STATE_INVALID | RATE_RANGE).all()
        assert (out["actions"][refused] == -1.0).all()
        for i in np.flatnonzero(refused):  # resume it where ClosedLoopMethod is
            swarm.core.set_memory(int(i), tick + 1, method.params[0, i], method.held[0, i])
        refusals += int(refused.sum())
        ok, keep = ~refused, torch.from_numpy(~refused)
        assert (out["steered"][ok] == int(tick % repeat == 0)).all()
        pairs = (("obs", out["obs"], obs[0]), ("fused", out["fused"], fused),
                 ("latents", out["selected"], steer_obs[:, head:head + k]),
                 ("params", out["params"], held), ("thrusts", out["actions"], actions[0]))
        for name, c, t in pairs:
            if ok.any():
                errors[name] = max(errors[name], max_err(c[ok], t[keep]))
        assert (out["neighbors"][ok] == 2).all()
        if bundle.steer.fade is not None:
            faded += int((bundle.steer.fade.weight(obs)[0][keep] < 1).sum())
        sim.step(actions)
    print(f"\n{steering.name}: {dict(errors)} over {STEPS} steps x 8 robots, actor every "
          f"{repeat}; {faded} robot-steps faded; {refusals} refused (a contact's body "
          "rate beyond the gyro's range)")
    # random actors crash and tumble (up to 88 % of the robot-steps beyond 35 rad/s); the
    # shipped bundles refuse at most a few
    assert STEPS * sim.num_drones - refusals >= MIN_COMPARED * STEPS * sim.num_drones
    if steering.name.startswith("shipped-"):
        assert refusals <= 0.01 * STEPS * sim.num_drones
    if bundle.steer.fade is not None:  # the fade is flown, not just recorded
        assert faded > 0
    assert errors.pop("params") < PARAMS_TOL
    assert errors.pop("thrusts") < THRUSTS_TOL
    assert max(errors.values()) < TOL
