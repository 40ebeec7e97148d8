"""A linear probe of the raw activation and its minimum-norm intervention (a baseline).

The probe ``y_hat = W x + b`` (``W`` is ``m x d``) is fitted by ridge least squares on an
activation dataset: ``min_{W, b} mean_i ||W x_i + b - y_i||^2 + ridge ||W||_F^2`` (the bias
is not penalised; the per-sample scale keeps ``ridge`` independent of the dataset size;
default ``1e-3``, small next to the fused activation's per-coordinate variance of about 0.1).

The intervention moves the probe's reading to a target ``y*`` with the smallest change of
``x``: ``u = W^T (W W^T)^{-1} (y* - y_hat)`` (``W``'s pseudo-inverse, which is that formula
when ``W`` has full row rank), clipped to norm ``eta``: ``x' = x + u min(1, eta / ||u||)``.
Unclipped, ``W x' + b = y*``. The default ``eta = 0.1`` is about 3% of the base policy's
typical ``||x||`` (3.6) and about twice the median unclipped ``||u||`` for velocity.

:class:`ProbeTarget` names what the probe reads (a dataset column, e.g. ``velocity``) and
the behavior record column that holds its target (``reference_velocity``). A probe is saved
as a directory: ``linear_probe.safetensors`` (``weight``, ``bias``) and ``config.json``.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import torch
from safetensors.torch import save_file

from clae_sdk.artifact_files import checked_state, read_artifact
from clae_sdk.atomic import atomic_write, atomic_write_text
from clae_sdk.dataset import ActivationDataset
from clae_sdk.errors import ClaeError

DEFAULT_RIDGE = 1e-3
DEFAULT_ETA = 0.1
WEIGHTS_FILE = "linear_probe.safetensors"
CONFIG_FILE = "config.json"
KIND = "linear_probe"


@dataclass(frozen=True)
class ProbeTarget:
    """The probed quantity: dataset and record column ``column``, target column ``target``."""

    column: str = "velocity"
    target: str = "reference_velocity"

    @classmethod
    def parse(cls, text: str, option: str = "--probe-target") -> ProbeTarget:
        """``"velocity:reference_velocity"`` as a target."""
        column, sep, target = text.partition(":")
        if not sep or not column or not target:
            raise ClaeError(f"{option} {text!r}: expected COLUMN:TARGET, e.g. "
                            "velocity:reference_velocity")
        return cls(column, target)


@dataclass
class LinearProbe:
    """``y_hat = weight @ x + bias`` with ``weight [m, d]``, ``bias [m]``."""

    weight: torch.Tensor
    bias: torch.Tensor
    target: ProbeTarget = field(default_factory=ProbeTarget)
    ridge: float = DEFAULT_RIDGE
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.weight = torch.as_tensor(self.weight, dtype=torch.float64).detach()
        self.bias = torch.as_tensor(self.bias, dtype=torch.float64).detach().reshape(-1)
        if self.weight.ndim != 2 or self.weight.shape[0] != self.bias.numel():
            raise ClaeError(f"linear probe weight {tuple(self.weight.shape)} and bias "
                            f"{tuple(self.bias.shape)} do not fit together")
        self._pinv = torch.linalg.pinv(self.weight)  # [d, m]: W^T (W W^T)^-1

    @property
    def d_in(self) -> int:
        return self.weight.shape[1]

    @property
    def d_out(self) -> int:
        return self.weight.shape[0]

    def to(self, device: str | torch.device) -> LinearProbe:
        """The same probe with its tensors on ``device``."""
        return LinearProbe(self.weight.to(device), self.bias.to(device), self.target,
                           self.ridge, dict(self.metadata))

    def read(self, x: torch.Tensor) -> torch.Tensor:
        """``y_hat [..., m]`` of activations ``x [..., d]`` (float64)."""
        return x.double() @ self.weight.T + self.bias

    def perturbation(self, x: torch.Tensor, y_star: torch.Tensor,
                     eta: float | None = DEFAULT_ETA) -> torch.Tensor:
        """The minimum-norm ``u`` with ``read(x + u) = y*``, clipped to norm ``eta``
        (``None``: unclipped); same shape and dtype as ``x``."""
        if x.shape[-1] != self.d_in:
            raise ClaeError(f"the linear probe reads {self.d_in}-d activations, got "
                            f"{x.shape[-1]}-d ones")
        delta = y_star.double().reshape(*x.shape[:-1], self.d_out) - self.read(x)
        u = delta @ self._pinv.T
        if eta is not None:
            norm = u.norm(dim=-1, keepdim=True)
            u = u * torch.where(norm > eta, eta / norm.clamp_min(1e-300), torch.ones_like(norm))
        return u.to(x.dtype)

    def save(self, path: str | Path) -> Path:
        """Write the probe directory atomically (weights first, then the config)."""
        path = Path(path)
        tensors = {"weight": self.weight.cpu().contiguous(), "bias": self.bias.cpu().contiguous()}
        atomic_write(path / WEIGHTS_FILE, lambda tmp: save_file(tensors, str(tmp)))
        config = {"kind": KIND, "d_in": self.d_in, "d_out": self.d_out, "ridge": self.ridge,
                  **asdict(self.target), "metadata": self.metadata}
        atomic_write_text(path / CONFIG_FILE, json.dumps(config, indent=2) + "\n")
        return path

    @classmethod
    def load(cls, path: str | Path, device: str | torch.device = "cpu") -> LinearProbe:
        """Read a probe directory written by :meth:`save`, checking kind and shapes."""
        path = Path(path)
        config, tensors = read_artifact(path, CONFIG_FILE, WEIGHTS_FILE, "a linear probe")
        if config.get("kind") != KIND:
            raise ClaeError(f"{path / CONFIG_FILE}: field 'kind' is {config.get('kind')!r}; "
                            f"accepted: {KIND!r}")
        try:
            d_in, d_out = int(config["d_in"]), int(config["d_out"])
            target = ProbeTarget(str(config["column"]), str(config["target"]))
            ridge = float(config["ridge"])
        except (KeyError, TypeError, ValueError) as exc:
            raise ClaeError(f"{path / CONFIG_FILE}: bad or missing field ({exc!r})") from exc
        expected = {"weight": torch.zeros(d_out, d_in), "bias": torch.zeros(d_out)}
        state = checked_state(tensors, expected, path / WEIGHTS_FILE,
                              f"{path / CONFIG_FILE} (d_in={d_in}, d_out={d_out})")
        probe = cls(state["weight"], state["bias"], target, ridge, config.get("metadata", {}))
        return probe.to(device)


def fit_linear_probe(x: torch.Tensor, y: torch.Tensor, target: ProbeTarget | None = None,
                     ridge: float = DEFAULT_RIDGE) -> LinearProbe:
    """Ridge least squares of ``y [n, m]`` (or ``[n]``) on ``x [n, d]`` (module doc)."""
    if ridge < 0:
        raise ClaeError(f"ridge must be >= 0, got {ridge}")
    x = x.double().reshape(x.shape[0], -1)
    y = y.double().reshape(y.shape[0], -1)
    if x.shape[0] != y.shape[0] or x.shape[0] < 2:
        raise ClaeError(f"a linear probe needs matching rows (>= 2); got {x.shape[0]} "
                        f"activations and {y.shape[0]} targets")
    mx, my = x.mean(0), y.mean(0)
    xc, yc = x - mx, y - my
    n = x.shape[0]
    gram = xc.T @ xc / n + ridge * torch.eye(x.shape[1], dtype=torch.float64)
    weight = torch.linalg.solve(gram, xc.T @ yc / n).T
    residual = yc - xc @ weight.T
    r2 = 1 - residual.pow(2).sum(0) / yc.pow(2).sum(0).clamp_min(1e-300)
    return LinearProbe(weight, my - weight @ mx, target or ProbeTarget(), ridge,
                       {"rows": n, "r2": [float(v) for v in r2]})


def fit_dataset_probe(data: ActivationDataset, target: ProbeTarget | None = None,
                      ridge: float = DEFAULT_RIDGE) -> LinearProbe:
    """The probe of ``data.columns[target.column]`` on ``data.activations``."""
    target = target or ProbeTarget()
    if target.column not in data.columns:
        raise ClaeError(f"activation dataset has no column {target.column!r}; columns: "
                        f"{', '.join(sorted(data.columns)) or '(none)'}")
    probe = fit_linear_probe(data.activations, data.columns[target.column], target, ridge)
    probe.metadata.update({k: data.metadata[k] for k in ("policy", "point", "scenario")
                           if k in data.metadata})
    return probe
