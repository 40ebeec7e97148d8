"""Activation datasets: activations plus per-step columns, in one safetensors file.

Tensors: ``activations`` (``N x d``), ``traj_id`` (``N``, for probe splits) and any
number of metric columns (``N`` or ``N x ...``). Metadata (policy, point, scenario) is
stored as JSON in the safetensors header.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError, safe_open
from safetensors.torch import save_file

from clae_sdk.atomic import atomic_write
from clae_sdk.errors import ClaeError

REQUIRED = ("activations", "traj_id")


@dataclass
class ActivationDataset:
    """Activations recorded at an intervention point, with trajectory ids and columns."""

    activations: torch.Tensor
    traj_id: torch.Tensor
    columns: dict[str, torch.Tensor] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        n = self.activations.shape[0]
        for name, value in {"traj_id": self.traj_id, **self.columns}.items():
            if value.shape[0] != n:
                raise ClaeError(f"column {name!r} has {value.shape[0]} rows, activations {n}")

    def save(self, path: str | Path) -> Path:
        """Write the dataset atomically (a temporary file renamed over ``path``)."""
        tensors = {"activations": self.activations, "traj_id": self.traj_id}
        tensors.update({f"column.{k}": v for k, v in self.columns.items()})
        tensors = {k: v.contiguous().cpu() for k, v in tensors.items()}
        meta = {"clae": json.dumps(self.metadata)}
        return atomic_write(path, lambda tmp: save_file(tensors, str(tmp), metadata=meta))

    @classmethod
    def load(cls, path: str | Path) -> ActivationDataset:
        path = Path(path)
        if not path.is_file():
            raise ClaeError(f"{path}: activation dataset not found")
        try:
            with safe_open(str(path), framework="pt") as f:
                tensors = {k: f.get_tensor(k) for k in f.keys()}
                meta = json.loads((f.metadata() or {}).get("clae", "{}"))
        except (SafetensorError, OSError, json.JSONDecodeError) as exc:
            raise ClaeError(f"{path}: not a readable activation dataset ({exc})") from exc
        missing = [k for k in REQUIRED if k not in tensors]
        if missing:
            raise ClaeError(f"{path}: missing tensor(s) {', '.join(missing)}")
        columns = {k[len("column."):]: v for k, v in tensors.items() if k.startswith("column.")}
        return cls(tensors["activations"], tensors["traj_id"], columns, meta)
