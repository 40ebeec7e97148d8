"""Saving and loading SAE bases as ``sae_weights.safetensors`` + ``cfg.json``."""

from __future__ import annotations

import json
from pathlib import Path

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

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
    cfg_path, weights_path = path / CFG_FILE, path / WEIGHTS_FILE
    for needed in (cfg_path, weights_path):
        if not needed.is_file():
            raise ClaeError(f"{needed}: file not found (an SAE directory holds {CFG_FILE} "
                            f"and {WEIGHTS_FILE})")
    try:
        data = json.loads(cfg_path.read_text())
    except json.JSONDecodeError as exc:
        raise ClaeError(f"{cfg_path}: not valid JSON ({exc})") from exc
    if "architecture" not in data:
        raise ClaeError(f"{cfg_path}: missing field 'architecture'")
    cls = get("sae_bases", data["architecture"])
    sae = cls(cls.config_class.from_dict(data, source=str(cfg_path)))
    try:
        tensors = load_file(str(weights_path))
    except (SafetensorError, OSError) as exc:
        raise ClaeError(f"{weights_path}: not a readable safetensors file ({exc})") from exc
    for name, param in sae.named_parameters():
        if name not in tensors:
            raise ClaeError(f"{weights_path}: missing tensor {name!r}")
        if tuple(tensors[name].shape) != tuple(param.shape):
            raise ClaeError(
                f"{weights_path}: tensor {name!r} has shape {tuple(tensors[name].shape)}, "
                f"but {cfg_path} (d_in={sae.cfg.d_in}, d_sae={sae.cfg.d_sae}) needs "
                f"{tuple(param.shape)}"
            )
    sae.load_state_dict({k: tensors[k] for k, _ in sae.named_parameters()})
    return sae.to(device)
