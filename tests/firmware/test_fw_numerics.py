"""The C core against torch float32 on 10,000 recorded and random observations:
fused activation, thrusts, SAE latents, edited activations and steering actions."""

from __future__ import annotations

import numpy as np
import torch
from fw_reference import (
    POINT,
    TOL,
    edit_form,
    edit_target,
    max_err,
    observations,
    random_params,
    steering_obs,
)

N = 10_000


def test_base_policy_fused_and_thrusts(compiled, recording):
    obs = observations(recording)
    assert len(obs) == N
    policy = compiled.bundle.policy
    with torch.no_grad():
        fused, actions = POINT.read(policy, obs), policy(obs)
    c_fused, c_actions = compiled.core.base(obs.numpy())
    errors = {"fused": max_err(c_fused, fused), "thrusts": max_err(c_actions, actions)}
    print(f"\n{compiled.name}: {errors}")
    assert max(errors.values()) < TOL


def test_sae_latents(steering, recording):
    """Every latent (reconstruction splice), or only the k selected ones the
    error-preserving export holds, in the steering policy's order."""
    bundle = steering.bundle
    with torch.no_grad():
        fused = POINT.read(bundle.policy, observations(recording))
        latents = bundle.sae.encode(fused)
    selected_only = bundle.steer.splice == "error_preserving"
    assert steering.core.dims["selected_only"] == int(selected_only)
    if selected_only:
        latents = latents[:, bundle.steer.latents]
    error = max_err(steering.core.sae_encode(fused.numpy()), latents)
    print(f"\n{steering.name}: latents {error:.3g} ({latents.shape[1]} encoded), active "
          f"{(latents > 0).float().mean():.2f}")
    assert error < TOL


def test_edits_and_edited_thrusts(steering, recording):
    bundle = steering.bundle
    obs = observations(recording)
    params = random_params(bundle, N)
    with torch.no_grad():
        fused = POINT.read(bundle.policy, obs)
        result = edit_form(bundle).apply(fused, params, edit_target(bundle))
        actions = POINT.run(bundle.policy, result.x, obs)
    c_edited, applied = steering.core.edit(fused.numpy(), params.numpy())
    c_actions = steering.core.actions(c_edited)
    finite = params.isfinite().all(-1).numpy()
    errors = {"edited": max_err(c_edited, result.x), "thrusts": max_err(c_actions, actions)}
    print(f"\n{steering.name}: {errors}, dropped {int(result.dropped)}")
    assert np.array_equal(applied.astype(bool), finite)
    assert np.array_equal(c_edited[~finite], fused.numpy()[~finite])
    assert max(errors.values()) < TOL


def test_steering_actions(steering, recording):
    bundle = steering.bundle
    with torch.no_grad():
        fused = POINT.read(bundle.policy, observations(recording))
        selected = bundle.sae.encode(fused)[:, bundle.steer.latents]
    obs = steering_obs(bundle, recording, selected)
    with torch.no_grad():
        params = bundle.steer.actor.act(obs, deterministic=True)
    # compared in the action box's unit coordinates: a head's output in (0, 1) is scaled by
    # the box's width (up to 9.5 for a gain), and so is its float32 rounding
    low, high = bundle.steer.actor.head.low, bundle.steer.actor.head.high
    c_params = torch.from_numpy(steering.core.steer(obs.numpy()))
    error = max_err((c_params - low) / (high - low), (params - low) / (high - low))
    print(f"\n{steering.name}: steering params (unit box) {error:.3g}, spread "
          f"{params.std(0).min():.3g}")
    assert len(obs) == N
    assert error < TOL
