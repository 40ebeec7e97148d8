"""Artifact directories (a JSON config plus safetensors weights): writing, and reading
with clear errors."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from clae_sdk.atomic import atomic_write, atomic_write_text
from clae_sdk.errors import ClaeError


def weights_hash(model: torch.nn.Module) -> str:
    """SHA-256 over parameter names and float32 bytes, in a fixed order."""
    digest = hashlib.sha256()
    for name, tensor in sorted(model.state_dict().items()):
        digest.update(name.encode())
        digest.update(tensor.detach().cpu().float().contiguous().numpy().tobytes())
    return digest.hexdigest()


def write_model_artifact(directory: Path, model: torch.nn.Module, config_file: str,
                         weights_file: str, config: dict[str, Any]) -> Path:
    """Write ``model``'s weights, then ``config`` plus their ``sha256``, each atomically."""
    tensors = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    atomic_write(directory / weights_file, lambda tmp: save_file(tensors, str(tmp)))
    config = {**config, "sha256": weights_hash(model)}
    atomic_write_text(directory / config_file, json.dumps(config, indent=2) + "\n")
    return directory


def require_field(config: dict[str, Any], cfg_path: Path, field: str,
                  accepted: Iterable[str]) -> None:
    """Fail naming the file and field unless ``config[field]`` is one of ``accepted``."""
    accepted = sorted(accepted)
    if config.get(field) not in accepted:
        raise ClaeError(f"{cfg_path}: field {field!r} is {config.get(field)!r}; accepted: "
                        + ", ".join(repr(a) for a in accepted))


def load_checked(model: torch.nn.Module, tensors: dict[str, torch.Tensor],
                 config: dict[str, Any], cfg_path: Path, weights_path: Path,
                 config_note: str) -> torch.nn.Module:
    """Load ``tensors`` into ``model`` after the shape check, then verify the recorded hash."""
    model.load_state_dict(checked_state(tensors, model.state_dict(), weights_path, config_note))
    if "sha256" in config and weights_hash(model) != config["sha256"]:
        raise ClaeError(f"{weights_path}: weights do not match the sha256 in {cfg_path} "
                        "(corrupt or edited file)")
    return model


def read_artifact(directory: Path, config_file: str, weights_file: str,
                  what: str) -> tuple[dict[str, Any], dict[str, torch.Tensor]]:
    """The parsed config and the tensors of ``directory``; errors name the file at fault."""
    cfg_path, weights_path = directory / config_file, directory / weights_file
    for needed in (cfg_path, weights_path):
        if not needed.is_file():
            raise ClaeError(f"{needed}: file not found ({what} holds {config_file} "
                            f"and {weights_file})")
    try:
        config = json.loads(cfg_path.read_text())
    except json.JSONDecodeError as exc:
        raise ClaeError(f"{cfg_path}: not valid JSON ({exc})") from exc
    try:
        tensors = load_file(str(weights_path))
    except (SafetensorError, OSError) as exc:
        raise ClaeError(f"{weights_path}: not a readable safetensors file ({exc})") from exc
    return config, tensors


def checked_state(tensors: dict[str, torch.Tensor], expected: dict[str, torch.Tensor],
                  weights_path: Path, config_note: str) -> dict[str, torch.Tensor]:
    """``tensors`` restricted to ``expected``'s names, after checking names and shapes.

    ``config_note`` says which config values imply the expected shapes."""
    for name, value in expected.items():
        if name not in tensors:
            raise ClaeError(f"{weights_path}: missing tensor {name!r}")
        if tuple(tensors[name].shape) != tuple(value.shape):
            raise ClaeError(f"{weights_path}: tensor {name!r} has shape "
                            f"{tuple(tensors[name].shape)}, but {config_note} needs "
                            f"{tuple(value.shape)}")
    return {name: tensors[name] for name in expected}


def read_checkpoint(path: Path, map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """The training state a ``--resume`` continues from; a file that is not one (cut off,
    corrupt, another format) is a :class:`ClaeError` naming it and the way out."""
    try:
        state = torch.load(path, map_location=map_location, weights_only=False)
    except Exception as exc:  # truncated zip, bad pickle, not a torch file at all
        raise ClaeError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc}); "
                        "run again without --resume to start fresh, or delete the file") from exc
    if not isinstance(state, dict):
        raise ClaeError(f"{path}: not a checkpoint (holds a {type(state).__name__}); run "
                        "again without --resume to start fresh, or delete the file")
    return state
