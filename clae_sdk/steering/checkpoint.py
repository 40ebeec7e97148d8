"""Steering-policy files: ``actor.safetensors`` + ``config.json`` with a weights hash.

The whole :class:`ActorCritic` is saved (the critic is small and lets training be
warm-started); :func:`load_actor` returns it frozen, for deterministic evaluation with
``model.act(obs)``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import save_file

from clae_sdk.artifact_files import checked_state, read_artifact
from clae_sdk.atomic import atomic_write, atomic_write_text
from clae_sdk.errors import ClaeError
from clae_sdk.policies.base import freeze
from clae_sdk.policies.checkpoint import weights_hash
from clae_sdk.steering.actor_critic import ActorCritic
from clae_sdk.steering.heads import HEADS

WEIGHTS_FILE = "actor.safetensors"
CONFIG_FILE = "config.json"
ARCHITECTURE = "steering_actor_critic"


def save_actor(model: ActorCritic, path: str | Path, extra: dict[str, Any] | None = None) -> Path:
    """Write the policy directory atomically (weights first, then the config)."""
    path = Path(path)
    tensors = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    atomic_write(path / WEIGHTS_FILE, lambda tmp: save_file(tensors, str(tmp)))
    config = {"architecture": ARCHITECTURE, **model.config(), "sha256": weights_hash(model),
              **(extra or {})}
    atomic_write_text(path / CONFIG_FILE, json.dumps(config, indent=2) + "\n")
    return path


def load_actor(path: str | Path, device: str | torch.device = "cpu") -> ActorCritic:
    """Load a policy directory, checking architecture, head, shapes and the weights hash."""
    path = Path(path)
    config, tensors = read_artifact(path, CONFIG_FILE, WEIGHTS_FILE, "a steering policy")
    cfg_path, weights_path = path / CONFIG_FILE, path / WEIGHTS_FILE
    if config.get("architecture") != ARCHITECTURE:
        raise ClaeError(f"{cfg_path}: field 'architecture' is {config.get('architecture')!r}; "
                        f"accepted: {ARCHITECTURE!r}")
    if config.get("head") not in HEADS:
        raise ClaeError(f"{cfg_path}: field 'head' is {config.get('head')!r}; "
                        f"accepted: {', '.join(sorted(HEADS))}")
    try:
        model = ActorCritic(int(config["obs_dim"]), torch.tensor(config["action_low"]),
                            torch.tensor(config["action_high"]), config["head"],
                            int(config["hidden"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise ClaeError(f"{cfg_path}: bad or missing field ({exc!r})") from exc
    note = f"{cfg_path} (obs_dim={model.obs_dim}, hidden={model.hidden}, head={model.head_name})"
    model.load_state_dict(checked_state(tensors, model.state_dict(), weights_path, note))
    if "sha256" in config and weights_hash(model) != config["sha256"]:
        raise ClaeError(f"{weights_path}: weights do not match the sha256 in {cfg_path} "
                        "(corrupt or edited file)")
    return freeze(model.to(device))
