"""Refusing bundles the onboard core cannot run: kinds it lacks and shapes over its limits."""

from __future__ import annotations

from pathlib import Path

import torch

from clae_sdk.errors import ClaeError
from clae_sdk.export.bundle import FirmwareBundle
from clae_sdk.export.limits import (
    ACTION_DIM,
    BEHAVIORS,
    EDIT_FORMS,
    HEADS,
    LIMITS,
    OBS_DIM,
    SAE_ARCHITECTURES,
    SPLICES,
)


def _accepted(values) -> str:
    return ", ".join(repr(v) for v in values)


def _at_most(where: Path, what: str, value: int, limit: str) -> None:
    if value > LIMITS[limit]:
        raise ClaeError(f"{where}: {what} is {value}, but the firmware core holds at most "
                        f"{LIMITS[limit]} ({limit} in firmware/core/clae_config.h)")


def _finite(where: Path, module: torch.nn.Module) -> None:
    for name, tensor in module.state_dict().items():
        if not bool(torch.isfinite(tensor).all()):
            raise ClaeError(f"{where}: tensor {name!r} has non-finite values")


def check_base(bundle: FirmwareBundle) -> None:
    """The attention policy's sizes: obs 40, 4 actions, H and the feed-forward width."""
    from clae_sdk.policies.checkpoint import CONFIG_FILE

    cfg, where = bundle.policy.cfg, bundle.policy_dir / CONFIG_FILE
    if cfg.action_dim != ACTION_DIM:
        raise ClaeError(f"{where}: field 'action_dim' is {cfg.action_dim}; accepted: "
                        f"{ACTION_DIM}")
    if bundle.policy.obs_mean.numel() != OBS_DIM:
        raise ClaeError(f"{where}: the policy takes {bundle.policy.obs_mean.numel()} "
                        f"observations; the firmware core assembles {OBS_DIM}")
    _at_most(where, "field 'hidden'", cfg.hidden, "CLAE_MAX_HIDDEN")
    _at_most(where, "field 'feed_forward'", cfg.feed_forward, "CLAE_MAX_FEED_FORWARD")
    _finite(where, bundle.policy)


def check_sae(bundle: FirmwareBundle) -> None:
    """A standard ReLU SAE on the fused activation, within the latent limit (for the
    error-preserving splice the core holds only the selected latents: no limit on d_sae)."""
    from clae_sdk.sae.io import CFG_FILE

    sae, where = bundle.sae, bundle.sae_dir / CFG_FILE
    if sae.architecture not in SAE_ARCHITECTURES:
        raise ClaeError(f"{where}: field 'architecture' is {sae.architecture!r}; the firmware "
                        f"core supports: {_accepted(SAE_ARCHITECTURES)}")
    fused = 3 * bundle.policy.cfg.hidden
    if sae.cfg.d_in != fused:
        raise ClaeError(f"{where}: field 'd_in' is {sae.cfg.d_in}, but the base policy's "
                        f"fused activation has {fused} values")
    if bundle.steer is None or bundle.steer.splice != "error_preserving":
        _at_most(where, "field 'd_sae'", sae.cfg.d_sae, "CLAE_MAX_D_SAE")
    if sae.cfg.d_sae > 65535:
        raise ClaeError(f"{where}: field 'd_sae' is {sae.cfg.d_sae}; latent indices are "
                        "uint16 in the firmware core (at most 65535)")
    _finite(where, sae)


def check_steer(bundle: FirmwareBundle) -> None:
    """Behavior, edit form, splice, head and every size of the steering part."""
    from clae_sdk.plugins import get
    from clae_sdk.steering.build import check_latents
    from clae_sdk.steering.checkpoint import CONFIG_FILE

    steer, where = bundle.steer, bundle.steer.record_path
    if steer.behavior not in BEHAVIORS:
        raise ClaeError(f"{where}: field 'behavior' is {steer.behavior!r}; the firmware core "
                        f"has heads for: {_accepted(BEHAVIORS)} (a new behavior needs a head "
                        "function in firmware/core/clae_behavior.c)")
    if steer.edit not in EDIT_FORMS:
        raise ClaeError(f"{where}: field 'edit' is {steer.edit!r}; the firmware core supports: "
                        f"{_accepted(EDIT_FORMS)}")
    if steer.splice not in SPLICES:
        raise ClaeError(f"{where}: field 'splice' is {steer.splice!r}; accepted: "
                        f"{_accepted(SPLICES)}")
    k, d_sae = len(steer.latents), bundle.sae.cfg.d_sae
    if k < 1 or len(set(steer.latents)) != k:
        raise ClaeError(f"{where}: field 'latents' {steer.latents} must list distinct indices")
    check_latents(steer.latents, d_sae, option=f"{where}: field 'latents'")
    _at_most(where, "the number of latents", k, "CLAE_MAX_LATENTS")
    num_params = get("edit_forms", steer.edit).num_params(k)
    _at_most(where, "the number of edit parameters", num_params, "CLAE_MAX_PARAMS")
    head_dim = BEHAVIORS[steer.behavior][1]
    _at_most(where, "the behavior head", head_dim, "CLAE_MAX_HEAD_DIM")
    actor, actor_cfg = steer.actor, steer.actor_dir / CONFIG_FILE
    if actor.head_name not in HEADS:
        raise ClaeError(f"{actor_cfg}: field 'head' is {actor.head_name!r}; the firmware core "
                        f"supports: {_accepted(HEADS)}")
    obs_dim = head_dim + k + num_params
    if actor.obs_dim != obs_dim or actor.action_dim != num_params:
        raise ClaeError(f"{actor_cfg}: fields 'obs_dim' / 'action_dim' are {actor.obs_dim} / "
                        f"{actor.action_dim}, but behavior {steer.behavior!r} with {k} latents "
                        f"and edit {steer.edit!r} needs {obs_dim} / {num_params}")
    _at_most(actor_cfg, "field 'hidden'", actor.hidden, "CLAE_MAX_STEER_HIDDEN")
    _finite(actor_cfg, actor)


def check_bundle(bundle: FirmwareBundle) -> None:
    """Raise :class:`ClaeError` unless every part of ``bundle`` fits the core."""
    check_base(bundle)
    if bundle.sae is not None:
        check_sae(bundle)
    if bundle.steer is not None:
        check_steer(bundle)
