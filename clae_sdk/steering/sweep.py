"""Tuning one constant on the sweep worlds: a baseline's (fixed-scalar ``alpha``,
linear-probe ``eta``) or the seed of a trained steering policy
(:mod:`clae_sdk.steering.candidates`).

Every value of a grid is evaluated with :func:`evaluate_method` on a small budget
(``SWEEP_EPISODES = 100`` episodes) of worlds seeded with ``SWEEP_SEED``, one more than the
evaluation seed, so the choice is not tuned on the worlds it is reported on. The chosen
value has the best behavior metric (lowest by default: behavior metrics are errors) among
the values whose collision-free rate is at most ``cf_tolerance`` (1 percentage point)
below the base policy's on the same worlds (and, given ``sr_tolerance``, whose success rate
is at most that below the base's); ties go to the smaller ``|value|``. Both grids
contain 0, which is the base policy itself, so some value always qualifies.

Grids: ``alpha`` in ``DEFAULT_ALPHAS`` (symmetric, for a unit-norm decoder direction;
the fused activation has ``||x||`` about 3.6 and per-coordinate std about 0.3), ``eta`` in
``DEFAULT_ETAS`` (activation units, see :mod:`clae_sdk.linear_probe`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

from clae_sdk.behavior import Behavior
from clae_sdk.errors import ClaeError
from clae_sdk.eval import DEFAULT_SEED
from clae_sdk.metrics import GENERAL_METRICS
from clae_sdk.steering.evaluate import evaluate_method, resolve_behavior
from clae_sdk.steering.methods import SteeringMethod

DEFAULT_ALPHAS = (-2.0, -1.0, -0.5, -0.25, -0.1, 0.0, 0.1, 0.25, 0.5, 1.0, 2.0)
DEFAULT_ETAS = (0.0, 0.025, 0.05, 0.1, 0.2, 0.4, 0.8)
SWEEP_EPISODES = 100
SWEEP_SEED_OFFSET = 1  # sweeps run on the worlds of the evaluation seed + 1
SWEEP_SEED = DEFAULT_SEED + SWEEP_SEED_OFFSET
CF_TOLERANCE = 0.01
SR_TOLERANCE = 0.02  # the success-rate limit a choice may also keep (candidates.py)


@dataclass
class SweepResult:
    """Every value's metrics, the base's, and the choice (``feasible``: within tolerance)."""

    parameter: str
    metric: str
    chosen: float
    feasible: bool
    base: dict[str, float]
    rows: list[dict[str, float]] = field(default_factory=list)
    cf_tolerance: float = CF_TOLERANCE
    episodes: int = SWEEP_EPISODES
    seed: int = SWEEP_SEED
    sr_tolerance: float | None = None

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def choose(rows: Sequence[dict[str, float]], parameter: str, metric: str, base_cf: float,
           cf_tolerance: float = CF_TOLERANCE, maximize: bool = False,
           base_sr: float | None = None, sr_tolerance: float | None = None
           ) -> tuple[float, bool]:
    """The best feasible value (module doc; with ``sr_tolerance`` the success rate must
    also be at most that below ``base_sr``); with none feasible, the value closest to the
    limits (for CF alone: the highest-CF value)."""
    sign = -1.0 if maximize else 1.0

    def shortfall(row: dict[str, float]) -> float:
        short = max(0.0, base_cf - cf_tolerance - row["collision_free_rate"] - 1e-12)
        if sr_tolerance is not None and base_sr is not None:
            short += max(0.0, base_sr - sr_tolerance - row["success_rate"] - 1e-12)
        return short

    ok = [r for r in rows if shortfall(r) == 0.0 and math.isfinite(r[metric])]
    if ok:
        best = min(ok, key=lambda r: (sign * r[metric], abs(r[parameter])))
        return float(best[parameter]), True
    best = min(rows, key=lambda r: (shortfall(r), abs(r[parameter])))
    return float(best[parameter]), False


def sweep_parameter(make: Callable[[float], SteeringMethod], parameter: str,
                    values: Sequence[float], behavior: str | Behavior, base: SteeringMethod,
                    metric: str | None = None, maximize: bool = False,
                    cf_tolerance: float = CF_TOLERANCE, episodes: int = SWEEP_EPISODES,
                    seed: int = SWEEP_SEED, sr_tolerance: float | None = None,
                    **evaluation: Any) -> SweepResult:
    """Evaluate ``make(value)`` for every value and ``base``; choose (module doc).

    ``metric``: the behavior metric to optimise (default: the first one the behavior
    reports); ``sr_tolerance``: also keep the success rate within it of the base's;
    ``evaluation``: other :func:`evaluate_method` arguments (batch, device...)."""
    if not values:
        raise ValueError(f"the {parameter} grid is empty")
    behavior = resolve_behavior(behavior)
    settings = {"episodes": episodes, "seed": seed, **evaluation}
    base_metrics = evaluate_method(base, behavior, **settings)
    names = [k for k in base_metrics if k not in GENERAL_METRICS]
    if metric is None and not names:
        raise ClaeError(f"behavior {behavior.name!r} reports no metric to tune {parameter} on")
    metric = metric or names[0]
    if metric not in names:
        raise ClaeError(f"unknown behavior metric {metric!r}; available: {', '.join(names)}")
    rows = [{parameter: float(v), **evaluate_method(make(float(v)), behavior, **settings)}
            for v in values]
    chosen, feasible = choose(rows, parameter, metric, base_metrics["collision_free_rate"],
                              cf_tolerance, maximize, base_metrics["success_rate"],
                              sr_tolerance)
    return SweepResult(parameter, metric, chosen, feasible, base_metrics, rows, cf_tolerance,
                       episodes, seed, sr_tolerance)


def sweep_alpha(make: Callable[[float], SteeringMethod], behavior: str | Behavior,
                base: SteeringMethod, alphas: Sequence[float] = DEFAULT_ALPHAS,
                **options: Any) -> SweepResult:
    """:func:`sweep_parameter` over fixed-scalar step sizes ``alpha``."""
    return sweep_parameter(make, "alpha", alphas, behavior, base, **options)


def sweep_eta(make: Callable[[float], SteeringMethod], behavior: str | Behavior,
              base: SteeringMethod, etas: Sequence[float] = DEFAULT_ETAS,
              **options: Any) -> SweepResult:
    """:func:`sweep_parameter` over linear-probe clip norms ``eta``."""
    return sweep_parameter(make, "eta", etas, behavior, base, **options)
