"""Reading artifact directories (a JSON config plus safetensors weights) with clear errors."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file

from clae_sdk.errors import ClaeError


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
