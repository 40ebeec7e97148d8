"""The checks of a resolved run config that need the registry or several fields at once.

Names (device, policy, scenarios, probe metrics, edit form, head, methods), the pairing
of closed-loop methods with the trained edit form, PPO's batch arithmetic, and latent
indices against the SAE size when it is known (``[sae] d_sae``, or the ``cfg.json`` of
an existing ``[sae] path``). Each failure is one :class:`~clae_sdk.errors.RunFileError`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

from clae_sdk.errors import ClaeError, RunFileError
from clae_sdk.runfile.config import RunConfig, pick

if TYPE_CHECKING:
    from clae_sdk.steering.fade import EditFade


def _fail(cfg: RunConfig, key: str, message: str) -> RunFileError:
    return RunFileError(cfg.source, key, message)


def _choice(cfg: RunConfig, key: str, value: str, accepted: list[str], what: str) -> None:
    if value not in accepted:
        raise _fail(cfg, key, f"unknown {what} {value!r}; available: "
                    f"{', '.join(accepted) or '(none registered)'}")


def run_path(cfg: RunConfig, path: str) -> Path:
    """A ``path`` field of the config: relative paths start from the run directory
    (normalised lexically, so ``../other/sae`` works before the run directory exists)."""
    return Path(os.path.normpath(Path(cfg.run.out) / path))


def trained_methods(cfg: RunConfig) -> list[str]:
    """The evaluated methods that need a trained policy: a steering policy (``clae``,
    ``multiplicative``) or a trained navigation policy (``fine-tune``, ``scratch``)."""
    from clae_sdk.steering.method_specs import TRAINED_METHODS

    return [m for m in cfg.eval.methods if m in TRAINED_METHODS]


def trains_steering(cfg: RunConfig) -> bool:
    """Whether the run trains (a trained method and no steer path)."""
    return bool(trained_methods(cfg)) and cfg.steer.path is None


def _check_names(cfg: RunConfig) -> None:
    from clae_sdk.device import resolve_device
    from clae_sdk.plugins import get_registry
    from clae_sdk.steering.build import trainable_edit_forms
    from clae_sdk.steering.heads import HEADS

    registry = get_registry()
    try:
        resolve_device(cfg.run.device)
    except ClaeError as exc:
        raise _fail(cfg, "run.device", str(exc)) from None
    policies = registry.names("policies")
    able = [p for p in policies if registry.get("policies", p).intervention_point]
    if cfg.policy.name not in able and not Path(cfg.policy.name).is_dir():
        raise _fail(cfg, "policy.name", f"unknown policy {cfg.policy.name!r}; available: "
                    f"{', '.join(able)}, or a checkpoint directory")
    for key, value in (("collect.scenario", cfg.collect.scenario),
                       ("steer.scenario", cfg.steer.scenario),
                       ("eval.scenario", cfg.eval.scenario)):
        _choice(cfg, key, value, registry.names("scenarios"), "scenario")
    for metric in cfg.probe.metrics:
        _choice(cfg, "probe.metrics", metric, registry.names("probe_metrics"), "probe metric")
    _choice(cfg, "steer.edit", cfg.steer.edit, trainable_edit_forms(), "edit form")
    _choice(cfg, "steer.head", cfg.steer.head, sorted(HEADS), "head")


def _check_methods(cfg: RunConfig) -> None:
    from clae_sdk.linear_probe import ProbeTarget
    from clae_sdk.steering.method_specs import METHODS

    for method in cfg.eval.methods:
        _choice(cfg, "eval.methods", method, list(METHODS), "method")
    if len(set(cfg.eval.methods)) != len(cfg.eval.methods):
        raise _fail(cfg, "eval.methods", f"a method is listed twice: {cfg.eval.methods}")
    trained = trained_methods(cfg)
    if len(trained) > 1:
        raise _fail(cfg, "eval.methods", f"{' and '.join(trained)} need different trained "
                    "policies; a run trains one: put them in separate run files")
    if trains_steering(cfg):
        _check_training(cfg, trained[0])
    try:
        ProbeTarget.parse(cfg.eval.probe_target, "eval.probe_target")
    except ClaeError as exc:
        raise _fail(cfg, "eval.probe_target", str(exc)) from None


def _check_training(cfg: RunConfig, method: str) -> None:
    """The ``[steer]`` settings ``method`` can be trained with."""
    from clae_sdk.steering.method_specs import CLOSED_LOOP_EDITS

    if method in CLOSED_LOOP_EDITS:
        want = CLOSED_LOOP_EDITS[method]
        if cfg.steer.edit != want:
            raise _fail(cfg, "steer.edit", f"{cfg.steer.edit!r} is trained, but eval method "
                        f"{method!r} evaluates the {want!r} edit form; accepted: {want}")
        _check_fade(cfg)
        return
    if cfg.steer.head != "gaussian":
        raise _fail(cfg, "steer.head", f"{cfg.steer.head!r}, but {method} trains a Gaussian "
                    "around the policy's thrusts; accepted: gaussian")
    if cfg.steer.action_repeat != 1:
        raise _fail(cfg, "steer.action_repeat", f"{cfg.steer.action_repeat}, but {method} "
                    "trains a policy that acts at every simulator step; accepted: 1")
    if _check_fade(cfg) is not None:
        raise _fail(cfg, "steer.fade_far", f"{cfg.steer.fade_far}, but {method} flies "
                    "thrusts, not edits, and has none to fade; accepted: 0")


def _check_fade(cfg: RunConfig) -> EditFade | None:
    """The run's edit fade (``EditFade.from_settings``), a bad pair failing on its field."""
    from clae_sdk.steering.fade import EditFade

    near, far = cfg.steer.fade_near, cfg.steer.fade_far
    try:
        return EditFade.from_settings(near, far)
    except ClaeError:
        raise _fail(cfg, "steer.fade_near", f"{near} with fade_far {far}; accepted: "
                    "0 <= fade_near < fade_far (m), or both 0 (no fade)") from None


def _check_ppo(cfg: RunConfig) -> None:
    from clae_sdk.steering.ppo import PPOConfig, check_batch

    if not trains_steering(cfg):
        return
    ppo = pick(PPOConfig, cfg.steer, seed=cfg.run.seed, device=cfg.run.device)
    try:
        check_batch(ppo, cfg.steer.num_envs * cfg.steer.num_drones)
    except ClaeError as exc:
        raise _fail(cfg, "steer.total_steps", f"{exc} (num_agents = num_envs x num_drones)"
                    ) from None


def known_d_sae(cfg: RunConfig) -> tuple[int, str] | None:
    """The SAE size and where it comes from, when it is known before running."""
    if cfg.sae.path is None:
        return cfg.sae.d_sae, "sae.d_sae"
    path = run_path(cfg, cfg.sae.path) / "cfg.json"
    try:
        return int(json.loads(path.read_text())["d_sae"]), str(path)
    except (OSError, ValueError, KeyError, TypeError):
        return None  # made by an earlier run: checked once that run has written it


def check_sae_size(cfg: RunConfig, d_sae: int, where: str) -> None:
    """``probe.k`` and ``steer.latents`` must fit an SAE of ``d_sae`` latents."""
    if cfg.probe.path is None and cfg.probe.k > d_sae:
        raise _fail(cfg, "probe.k", f"{cfg.probe.k} latents asked for, but the SAE has "
                    f"d_sae={d_sae} ({where})")
    bad = [j for j in cfg.steer.latents or [] if not 0 <= j < d_sae]
    if bad:
        raise _fail(cfg, "steer.latents", f"latent index {bad[0]} out of range; the SAE has "
                    f"d_sae={d_sae} latents (0..{d_sae - 1}, {where})")


def _check_latents(cfg: RunConfig) -> None:
    latents = cfg.steer.latents
    if latents is not None:
        if not latents:
            raise _fail(cfg, "steer.latents", "empty; give latent indices or leave it out "
                        "for the probe's selection")
        if len(set(latents)) != len(latents):
            raise _fail(cfg, "steer.latents", f"a latent index is repeated: {latents}")
    known = known_d_sae(cfg)
    if known is not None:
        check_sae_size(cfg, *known)


def check_config(cfg: RunConfig) -> None:
    """Every check of this module, in file order."""
    _check_names(cfg)
    _check_methods(cfg)
    _check_ppo(cfg)
    _check_latents(cfg)
