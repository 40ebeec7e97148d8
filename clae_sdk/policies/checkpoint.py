"""Base-policy checkpoints: ``policy.safetensors`` + ``config.json`` with a weights hash."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import save_file

from clae_sdk.artifact_files import checked_state, read_artifact
from clae_sdk.atomic import atomic_write, atomic_write_text
from clae_sdk.errors import ClaeError
from clae_sdk.policies.attention import AttentionNavPolicy, AttentionPolicyConfig
from clae_sdk.policies.base import freeze

WEIGHTS_FILE = "policy.safetensors"
CONFIG_FILE = "config.json"
ARCHITECTURE = "attention_nav"


def weights_hash(model: torch.nn.Module) -> str:
    """SHA-256 over parameter names and float32 bytes, in a fixed order."""
    digest = hashlib.sha256()
    for name, tensor in sorted(model.state_dict().items()):
        digest.update(name.encode())
        digest.update(tensor.detach().cpu().float().contiguous().numpy().tobytes())
    return digest.hexdigest()


def save_policy(model: AttentionNavPolicy, path: str | Path,
                extra: dict[str, Any] | None = None) -> Path:
    """Write the checkpoint directory atomically (weights first, then the config)."""
    path = Path(path)
    tensors = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    atomic_write(path / WEIGHTS_FILE, lambda tmp: save_file(tensors, str(tmp)))
    config = {"architecture": ARCHITECTURE, "hidden": model.cfg.hidden,
              "feed_forward": model.cfg.feed_forward,
              "action_dim": model.cfg.action_dim, "obs_dim": 40,
              "intervention_point": "fused", "sha256": weights_hash(model), **(extra or {})}
    atomic_write_text(path / CONFIG_FILE, json.dumps(config, indent=2) + "\n")
    return path


def load_policy(path: str | Path, device: str | torch.device = "cpu") -> AttentionNavPolicy:
    """Load a checkpoint directory, checking architecture, shapes and the weights hash."""
    path = Path(path)
    config, tensors = read_artifact(path, CONFIG_FILE, WEIGHTS_FILE, "a policy checkpoint")
    cfg_path, weights_path = path / CONFIG_FILE, path / WEIGHTS_FILE
    if config.get("architecture") != ARCHITECTURE:
        raise ClaeError(f"{cfg_path}: field 'architecture' is {config.get('architecture')!r}; "
                        f"accepted: {ARCHITECTURE!r}")
    model = AttentionNavPolicy(AttentionPolicyConfig(
        hidden=int(config.get("hidden", 10)), action_dim=int(config.get("action_dim", 4)),
        feed_forward=int(config.get("feed_forward", AttentionPolicyConfig.feed_forward))))
    note = f"{cfg_path} (hidden={model.cfg.hidden}, feed_forward={model.cfg.feed_forward})"
    model.load_state_dict(checked_state(tensors, model.state_dict(), weights_path, note))
    if "sha256" in config and weights_hash(model) != config["sha256"]:
        raise ClaeError(f"{weights_path}: weights do not match the sha256 in {cfg_path} "
                        "(corrupt or edited file)")
    return freeze(model.to(device))
