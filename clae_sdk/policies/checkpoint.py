"""Base-policy checkpoints: ``policy.safetensors`` + ``config.json`` with a weights hash."""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import torch

from clae_sdk.artifact_files import (
    load_checked,
    read_artifact,
    require_field,
    write_model_artifact,
)
from clae_sdk.policies.attention import AttentionNavPolicy, AttentionPolicyConfig
from clae_sdk.policies.base import freeze

WEIGHTS_FILE = "policy.safetensors"
CONFIG_FILE = "config.json"
ARCHITECTURE = "attention_nav"
# the checkpoint the ``base`` policy loads and ``clae base train --ship`` replaces
SHIPPED_DIR = Path(str(resources.files("clae_sdk"))) / "artifacts" / "base_policy"


def save_policy(model: AttentionNavPolicy, path: str | Path,
                extra: dict[str, Any] | None = None) -> Path:
    """Write the checkpoint directory atomically (weights first, then the config)."""
    config = {"architecture": ARCHITECTURE, "hidden": model.cfg.hidden,
              "feed_forward": model.cfg.feed_forward,
              "action_dim": model.cfg.action_dim, "obs_dim": 40,
              "intervention_point": "fused", **(extra or {})}
    return write_model_artifact(Path(path), model, CONFIG_FILE, WEIGHTS_FILE, config)


def load_policy(path: str | Path, device: str | torch.device = "cpu") -> AttentionNavPolicy:
    """Load a checkpoint directory, checking architecture, shapes and the weights hash."""
    path = Path(path)
    config, tensors = read_artifact(path, CONFIG_FILE, WEIGHTS_FILE, "a policy checkpoint")
    cfg_path, weights_path = path / CONFIG_FILE, path / WEIGHTS_FILE
    require_field(config, cfg_path, "architecture", [ARCHITECTURE])
    model = AttentionNavPolicy(AttentionPolicyConfig(
        hidden=int(config.get("hidden", 10)), action_dim=int(config.get("action_dim", 4)),
        feed_forward=int(config.get("feed_forward", AttentionPolicyConfig.feed_forward))))
    note = f"{cfg_path} (hidden={model.cfg.hidden}, feed_forward={model.cfg.feed_forward})"
    load_checked(model, tensors, config, cfg_path, weights_path, note)
    return freeze(model.to(device))
