"""Saving and loading SAE bases as ``sae_weights.safetensors`` + ``cfg.json``."""

from __future__ import annotations

import json
from pathlib import Path

import torch
from safetensors.torch import save_file

from clae_sdk.artifact_files import checked_state, read_artifact
from clae_sdk.errors import ClaeError
from clae_sdk.sae.base import SAEBasis

WEIGHTS_FILE = "sae_weights.safetensors"
CFG_FILE = "cfg.json"


def save_sae(sae: SAEBasis, path: str | Path) -> Path:
    """Write the weights and config into directory ``path`` (created if missing)."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    tensors = {name: p.detach().cpu().contiguous() for name, p in sae.named_parameters()}
    save_file(tensors, str(path / WEIGHTS_FILE))
    (path / CFG_FILE).write_text(json.dumps(sae.config_dict(), indent=2) + "\n")
    return path


def load_sae(path: str | Path, device: str | torch.device = "cpu") -> SAEBasis:
    """Load an SAE saved by ``save_sae``; the class comes from ``cfg.json``'s ``architecture``."""
    from clae_sdk.plugins import get

    path = Path(path)
    data, tensors = read_artifact(path, CFG_FILE, WEIGHTS_FILE, "an SAE directory")
    cfg_path = path / CFG_FILE
    if "architecture" not in data:
        raise ClaeError(f"{cfg_path}: missing field 'architecture'")
    cls = get("sae_bases", data["architecture"])
    sae = cls(cls.config_class.from_dict(data, source=str(cfg_path)))
    note = f"{cfg_path} (d_in={sae.cfg.d_in}, d_sae={sae.cfg.d_sae})"
    sae.load_state_dict(checked_state(tensors, dict(sae.named_parameters()),
                                      path / WEIGHTS_FILE, note))
    return sae.to(device)
