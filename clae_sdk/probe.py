"""Probing: which SAE latents track a behavior, scored to be stable across trajectories.

For latent ``j`` and rollout metric ``y``, ``rho_js`` is the Pearson correlation on
trajectory split ``s``; the split-stable score is ``S_j = mean_s |rho_js| - std_s |rho_js|``.
Several metrics combine in one of two ways (``combine``):

* ``mean``: average the metrics' scores and keep ``S_b = TopK_j S_j``;
* ``per_metric``: the metrics take turns, each keeping its best latent not kept yet, until
  ``k`` are kept, so that every metric (for velocity: each axis and the speed) has latents
  of its own in the set.
"""

from __future__ import annotations

import json
from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import torch

from clae_sdk.atomic import atomic_write_text
from clae_sdk.errors import ClaeError

if TYPE_CHECKING:
    from clae_sdk.dataset import ActivationDataset
    from clae_sdk.sae.base import SAEBasis

DEFAULT_K = 8
DEFAULT_SPLITS = 5


class ProbeMetric(ABC):
    """A per-step scalar computed from a rollout record, used to find behavior latents.

    A plugin author sets ``name`` and implements ``compute(record)``: ``record`` maps
    column names (``"velocity"``, ``"position"``, ``"goal"``... each ``N x ...``) to
    tensors of the same length ``N``; the result is a ``N`` float tensor.
    """

    name: str
    columns: tuple[str, ...] = ()

    @abstractmethod
    def compute(self, record: Mapping[str, torch.Tensor]) -> torch.Tensor:
        """One value per recorded step."""


class ColumnMetric(ProbeMetric):
    """A probe metric that is one per-step record column of a behavior, as it is
    (``ColumnMetric("square_error", "group_error")``)."""

    def __init__(self, name: str, column: str):
        self.name, self.columns = name, (column,)

    def compute(self, record: Mapping[str, torch.Tensor]) -> torch.Tensor:
        return torch.as_tensor(record[self.columns[0]]).float()


def pearson(latents: torch.Tensor, y: torch.Tensor) -> torch.Tensor:
    """Pearson correlation of every latent column (``N x d``) with ``y`` (``N``); 0 if constant."""
    latents = latents.double() - latents.double().mean(0)
    y = y.double() - y.double().mean()
    denom = latents.norm(dim=0) * y.norm()
    rho = (latents * y[:, None]).sum(0) / denom.clamp_min(1e-12)
    return torch.where(denom > 1e-12, rho, torch.zeros_like(rho))


def split_ids(traj_ids: torch.Tensor, n_splits: int) -> torch.Tensor:
    """Assign each step to one of ``n_splits`` folds by its trajectory (whole trajectories)."""
    unique, inverse = torch.unique(traj_ids, return_inverse=True)
    if len(unique) < n_splits:
        raise ClaeError(f"probing needs at least {n_splits} trajectories, got {len(unique)}")
    return inverse % n_splits


def split_stable_scores(
    latents: torch.Tensor, y: torch.Tensor, traj_ids: torch.Tensor,
    n_splits: int = DEFAULT_SPLITS
) -> torch.Tensor:
    """``S_j = mean_s |rho_js| - std_s |rho_js|`` for every latent ``j``."""
    folds = split_ids(traj_ids, n_splits)
    rhos = torch.stack([pearson(latents[folds == s], y[folds == s]).abs() for s in range(n_splits)])
    return (rhos.mean(0) - rhos.std(0, unbiased=False)).float()


@dataclass
class ProbeResult:
    """Selected latents with every latent's combined and per-metric score."""

    selected: list[int]
    scores: list[float]
    per_metric: dict[str, list[float]]
    k: int
    n_splits: int
    combine: str = "mean"

    def save(self, path: str | Path) -> Path:
        return atomic_write_text(path, json.dumps(asdict(self), indent=2) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> ProbeResult:
        path = Path(path)
        try:
            data = json.loads(path.read_text())
            return cls(**data)
        except (OSError, json.JSONDecodeError, TypeError) as exc:
            raise ClaeError(f"{path}: not a probe result file ({exc})") from exc


COMBINE = ("mean", "per_metric")


def per_metric_top(per_metric: Mapping[str, torch.Tensor], k: int) -> list[int]:
    """The metrics take turns, each keeping its best latent not kept yet, until ``k``."""
    orders = [torch.argsort(s, descending=True).tolist() for s in per_metric.values()]
    chosen: list[int] = []
    while len(chosen) < min(k, len(orders[0])):
        for order in orders:
            best = next((j for j in order if j not in chosen), None)
            if best is not None and len(chosen) < k:
                chosen.append(best)
    return chosen


def probe(
    latents: torch.Tensor,
    metrics: Mapping[str, torch.Tensor],
    traj_ids: torch.Tensor,
    k: int,
    n_splits: int = DEFAULT_SPLITS,
    combine: str = "mean",
) -> ProbeResult:
    """Score every latent against each metric and keep ``k`` by ``combine`` (see the
    module docstring)."""
    if not metrics:
        raise ClaeError("probing needs at least one metric")
    if not 1 <= k <= latents.shape[-1]:
        raise ClaeError(f"k must be in [1, {latents.shape[-1]}], got {k}")
    if combine not in COMBINE:
        raise ClaeError(f"combine must be one of {', '.join(COMBINE)}, got {combine!r}")
    per_metric = {
        name: split_stable_scores(latents, y.reshape(-1), traj_ids, n_splits)
        for name, y in metrics.items()
    }
    combined = torch.stack(list(per_metric.values())).mean(0)
    selected = (torch.topk(combined, k).indices.tolist() if combine == "mean"
                else per_metric_top(per_metric, k))
    return ProbeResult(
        selected=selected,
        scores=combined.tolist(),
        per_metric={name: s.tolist() for name, s in per_metric.items()},
        k=k,
        n_splits=n_splits,
        combine=combine,
    )


def metric_values(data: ActivationDataset, name: str, option: str = "--metric") -> torch.Tensor:
    """A registered probe metric computed on an activation dataset's columns, or a column.

    A registered metric is used when the dataset has every column it reads; otherwise a
    dataset column of that name is used as it is. ``option`` names the setting in errors."""
    from clae_sdk.plugins import get_registry

    registry = get_registry()
    metric = registry.get("probe_metrics", name) if name in registry.names("probe_metrics") \
        else None
    missing = [c for c in getattr(metric, "columns", ()) if c not in data.columns]
    if metric is not None and not missing:
        return metric.compute(data.columns).float()
    if name in data.columns:
        return data.columns[name].float().reshape(-1)
    if metric is not None:
        raise ClaeError(f"{option} {name!r} reads columns {', '.join(missing)}, which the "
                        f"dataset lacks; it has: {', '.join(sorted(data.columns))}")
    accepted = sorted(set(registry.names("probe_metrics")) | set(data.columns))
    raise ClaeError(f"{option} {name!r}: not a probe metric or dataset column; "
                    f"accepted: {', '.join(accepted)}")


def probe_dataset(data: ActivationDataset, sae: SAEBasis, metrics: list[str], k: int,
                  n_splits: int = DEFAULT_SPLITS, option: str = "--metric",
                  combine: str = "mean") -> ProbeResult:
    """:func:`probe` of ``sae``'s latents on an ``ActivationDataset`` against the named
    metrics (see :func:`metric_values`)."""
    with torch.no_grad():
        latents = sae.encode(data.activations.to(sae.W_dec.device)).cpu()
    values = {name: metric_values(data, name, option) for name in metrics}
    return probe(latents, values, data.traj_id, k=k, n_splits=n_splits, combine=combine)
