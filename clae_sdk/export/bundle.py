"""Reading a bundle for the firmware exporter: base policy, SAE, latents, steering policy.

A bundle is a run directory (or a shipped artifact laid out like one):

* ``policy/``: a base-policy checkpoint (optional; the shipped ``base`` otherwise);
* ``sae/``: the SAE directory; ``probe.json``: the probe result (``selected`` latents);
* ``steer/steer_config.json`` and ``steer/actor/``: the steering run record and policy.

A base-policy checkpoint directory on its own is a bundle too (base policy only). The SAE
is the bundle's own ``sae/``; a bundle without one (a run that reuses a sibling run's SAE,
e.g. the shipped ``velocity/multiplicative``) takes the directory that
``steer_config.json``'s field ``sae`` names, relative to the ``steer/`` directory (as
``clae eval --run`` reads it) or absolute.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from clae_sdk.errors import ClaeError
from clae_sdk.policies.attention import AttentionNavPolicy
from clae_sdk.sae.base import SAEBasis
from clae_sdk.steering.actor_critic import ActorCritic
from clae_sdk.steering.build import STEER_CONFIG as RECORD_FILE
from clae_sdk.steering.build import record_sae
from clae_sdk.steering.fade import EditFade, fade_from_record

STEER_CONFIG = f"steer/{RECORD_FILE}"
ACTOR_DIR = "steer/actor"


@dataclass
class SteerPart:
    """The steering half of a bundle: the run record's choices and the actor."""

    record_path: Path
    behavior: str
    edit: str
    splice: str
    latents: list[int]
    actor: ActorCritic
    actor_dir: Path
    action_repeat: int = 1
    fade: EditFade | None = None


@dataclass
class FirmwareBundle:
    """Everything the exporter writes, and the files it came from (for the hash)."""

    root: Path
    policy: AttentionNavPolicy
    policy_dir: Path
    sae: SAEBasis | None = None
    sae_dir: Path | None = None
    steer: SteerPart | None = None
    sources: list[Path] = field(default_factory=list)


def _read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ClaeError(f"{path}: cannot read JSON ({exc})") from exc
    if not isinstance(data, dict):
        raise ClaeError(f"{path}: expected a JSON object")
    return data


def _field(record: dict[str, Any], path: Path, name: str) -> Any:
    if name not in record:
        raise ClaeError(f"{path}: missing field {name!r}")
    return record[name]


def _latents(record: dict[str, Any], path: Path, root: Path) -> list[int]:
    """``latents`` of the run record; ``probe.json``'s ``selected``, if present, must agree."""
    try:
        latents = [int(j) for j in _field(record, path, "latents")]
    except (TypeError, ValueError) as exc:
        raise ClaeError(f"{path}: field 'latents' must be a list of integers ({exc})") from exc
    probe = root / "probe.json"
    if probe.is_file():
        selected = _field(_read_json(probe), probe, "selected")
        if [int(j) for j in selected] != latents:
            raise ClaeError(f"{probe}: field 'selected' is {selected}, but {path} field "
                            f"'latents' is {latents}; the steering policy was trained on "
                            "the latter")
    return latents


def _policy(root: Path) -> tuple[AttentionNavPolicy, Path]:
    from clae_sdk.policies.checkpoint import SHIPPED_DIR, load_policy

    directory = root / "policy" if (root / "policy").is_dir() else SHIPPED_DIR
    return load_policy(directory), directory


def _steer_part(root: Path) -> SteerPart:
    from clae_sdk.steering.checkpoint import load_actor

    path = root / STEER_CONFIG
    record = _read_json(path)
    policy = record.get("policy", "base")
    if policy != "base" and not (root / "policy").is_dir():
        raise ClaeError(f"{path}: field 'policy' is {policy!r}; put that checkpoint in "
                        f"{root / 'policy'} (the exporter reads the bundle's own files), "
                        "or use 'base'")
    point = record.get("point", "fused")
    if point != "fused":
        raise ClaeError(f"{path}: field 'point' is {point!r}; accepted: 'fused'")
    actor_dir = root / ACTOR_DIR
    return SteerPart(path, str(_field(record, path, "behavior")), str(_field(record, path, "edit")),
                     str(record.get("splice", "reconstruction")), _latents(record, path, root),
                     load_actor(actor_dir), actor_dir, _action_repeat(record, path),
                     fade_from_record(record, path))


def _action_repeat(record: dict[str, Any], path: Path) -> int:
    value = record.get("action_repeat", 1)
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 65535:
        raise ClaeError(f"{path}: field 'action_repeat' is {value!r}; accepted: an integer "
                        "from 1 to 65535 (simulator steps each edit is held for)")
    return value


def _sae_dir(root: Path) -> Path:
    """The bundle's own ``sae/``, else the directory ``steer_config.json`` records."""
    if (root / "sae").exists():
        return root / "sae"
    path = root / STEER_CONFIG
    recorded = _field(_read_json(path), path, "sae")
    if not isinstance(recorded, str) or not recorded:
        raise ClaeError(f"{path}: field 'sae' is {recorded!r}; expected the SAE directory "
                        "(relative to the steer/ directory, or absolute)")
    sae = Path(os.path.normpath(record_sae(path.parent, {"sae": recorded})))
    if not sae.is_dir():
        raise ClaeError(f"{path}: field 'sae' is {recorded!r}, i.e. {sae}, which is not a "
                        f"directory, and the bundle has no {root / 'sae'} of its own")
    return sae


def _policy_dir_sources(directory: Path) -> list[Path]:
    from clae_sdk.policies.checkpoint import CONFIG_FILE, WEIGHTS_FILE

    return [directory / CONFIG_FILE, directory / WEIGHTS_FILE]


def load_bundle(path: str | Path) -> FirmwareBundle:
    """Load a bundle directory (see the module doc); errors name the file at fault."""
    from clae_sdk.policies.checkpoint import ARCHITECTURE, load_policy
    from clae_sdk.policies.checkpoint import CONFIG_FILE as POLICY_CONFIG
    from clae_sdk.sae.io import CFG_FILE, WEIGHTS_FILE, load_sae
    from clae_sdk.steering.checkpoint import CONFIG_FILE
    from clae_sdk.steering.checkpoint import WEIGHTS_FILE as ACTOR_WEIGHTS

    root = Path(path)
    if not root.is_dir():
        raise ClaeError(f"--bundle {root}: not a directory")
    config = root / POLICY_CONFIG
    if config.is_file() and _read_json(config).get("architecture") == ARCHITECTURE:
        return FirmwareBundle(root, load_policy(root), root, sources=_policy_dir_sources(root))
    has = {name: (root / name).exists() for name in ("policy", "sae", STEER_CONFIG)}
    if not any(has.values()):
        raise ClaeError(f"--bundle {root}: not a bundle; expected a base-policy checkpoint "
                        f"(config.json with architecture {ARCHITECTURE!r}) or a run directory "
                        f"with policy/, sae/ and {STEER_CONFIG}")
    policy, policy_dir = _policy(root)
    bundle = FirmwareBundle(root, policy, policy_dir, sources=_policy_dir_sources(policy_dir))
    if has["sae"] or has[STEER_CONFIG]:
        bundle.sae_dir = _sae_dir(root)
        bundle.sae = load_sae(bundle.sae_dir)
        bundle.sources += [bundle.sae_dir / CFG_FILE, bundle.sae_dir / WEIGHTS_FILE]
    if has[STEER_CONFIG]:
        bundle.steer = _steer_part(root)
        probe = root / "probe.json"
        bundle.sources += ([probe] if probe.is_file() else []) + [
            bundle.steer.record_path, bundle.steer.actor_dir / CONFIG_FILE,
            bundle.steer.actor_dir / ACTOR_WEIGHTS]
    return bundle
