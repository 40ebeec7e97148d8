"""One evaluation split into blocks of simulator batches across workers, with exactly the
numbers of one process.

Episode ``k`` of an evaluation is env ``k mod B`` of simulator batch ``k div B``
(:mod:`clae_sdk.eval`), so the unit of a block is a batch of ``eval.batch`` episodes: a
block runs its batches only (:func:`~clae_sdk.eval.episode_outcomes`' ``batches``), after
resetting and starting the ones before it, so every episode keeps its world, reference and
simulator state. The general metrics are computed once from every episode's outcomes in
episode order, and the behavior metrics from the blocks of steps
(:class:`~clae_sdk.steering.streaming.StreamingBehaviorMetrics`) that one process would
reduce, combined in the same order: block boundaries fall where a step block ends, so a
block of steps never spans two workers. A behavior whose metrics are not streamable is
evaluated in one block.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import torch

from clae_sdk.behavior import Behavior
from clae_sdk.eval import DEFAULT_BATCH, DEFAULT_SEED, episode_batches
from clae_sdk.steering.method_specs import MethodSpec
from clae_sdk.steering.streaming import DEFAULT_BLOCK_STEPS

SWEPT = {"fixed-scalar": "alpha", "linear-probe": "eta"}
"""The constant each method sweeps when the run does not give it."""

Mapper = Callable[[Callable[..., Any], Sequence[tuple[Any, ...]]], list[Any]]
"""``mapper(fn, calls)``: ``[fn(*args) for args in calls]``, run wherever it likes."""


@dataclass(frozen=True)
class EvalSettings:
    """The evaluation every block is a part of (``clae eval`` / ``[eval]`` settings)."""

    episodes: int = 1000
    seed: int = DEFAULT_SEED
    batch: int = DEFAULT_BATCH
    scenario: str | None = None
    device: str = "cpu"
    num_drones: int = 8
    episode_seconds: float = 15.0
    block_steps: int = DEFAULT_BLOCK_STEPS
    threads: int = 1


@dataclass
class BlockResult:
    """One block's episode outcomes and its step blocks' ``(rows, metrics)``, in order."""

    outcomes: tuple[torch.Tensor, ...]
    step_blocks: list[tuple[int, dict[str, float]]] = field(default_factory=list)


class _Recording:
    """A behavior whose ``metrics`` also records each call's row count and values."""

    def __init__(self, behavior: Behavior, into: list[tuple[int, dict[str, float]]]):
        self._behavior, self._into = behavior, into

    def __getattr__(self, name: str) -> Any:
        return getattr(self._behavior, name)

    def metrics(self, record: dict[str, torch.Tensor]) -> dict[str, float]:
        values = self._behavior.metrics(record)
        self._into.append((next(iter(record.values())).shape[0],
                           {k: float(v) for k, v in values.items()}))
        return values


def episode_blocks(settings: EvalSettings, episode_steps: int, blocks: int,
                   streamable: bool = True) -> list[range]:
    """At most ``blocks`` ranges of simulator batches covering the evaluation, each
    starting where a block of ``block_steps`` steps starts."""
    batches = episode_batches(settings.episodes, settings.batch)
    if not streamable:
        return [range(batches)]
    unit = settings.block_steps // math.gcd(episode_steps, settings.block_steps)
    units = math.ceil(batches / unit)
    per = math.ceil(units / max(1, min(blocks, units))) * unit
    return [range(start, min(start + per, batches)) for start in range(0, batches, per)]


def evaluate_block(spec: MethodSpec, behavior_name: str, task_weights: dict[str, float],
                   settings: EvalSettings, batches: range | None) -> BlockResult:
    """Evaluate ``spec``'s method (no sweep: its ``alpha`` / ``eta`` given) on the
    simulator batches ``batches`` of the evaluation (None: all)."""
    from clae_sdk.device import torch_threads
    from clae_sdk.eval import episode_outcomes
    from clae_sdk.plugins import get_registry
    from clae_sdk.runfile.task_weights import with_task_weights
    from clae_sdk.steering.evaluate import MethodDriver
    from clae_sdk.steering.method_specs import build_method
    from clae_sdk.steering.streaming import StreamingBehaviorMetrics

    behavior = with_task_weights(get_registry().get("behaviors", behavior_name), task_weights)
    with torch_threads(settings.threads):
        method, _ = build_method(spec, behavior, settings.device)
        step_blocks: list[tuple[int, dict[str, float]]] = []
        metrics = StreamingBehaviorMetrics(_Recording(behavior, step_blocks),
                                           settings.block_steps)
        driver = MethodDriver(method, behavior, settings.seed, metrics)
        outcomes = episode_outcomes(driver, settings.scenario or behavior.scenario,
                                    settings.episodes, settings.seed, settings.batch,
                                    settings.num_drones, settings.episode_seconds,
                                    settings.device, False, None, None, batches)
        metrics.result()  # the last, partial block of steps
    return BlockResult(outcomes, step_blocks)


def combine_blocks(results: Sequence[BlockResult]) -> dict[str, float]:
    """The metrics of the whole evaluation from its blocks (in order), as one process
    computes them: general metrics over every episode at once, behavior metrics as
    ``StreamingBehaviorMetrics`` sums its step blocks, in the same order."""
    from clae_sdk.metrics import summarize

    general = summarize(*(torch.cat([r.outcomes[k] for r in results]) for k in range(4)))
    sums: dict[str, float] = {}
    rows = 0
    for result in results:
        for count, values in result.step_blocks:
            for name, value in values.items():
                sums[name] = sums.get(name, 0.0) + count * value
            rows += count
    return {**general.as_dict(), **({k: v / rows for k, v in sums.items()} if rows else {})}


def evaluate_sharded(spec: MethodSpec, behavior: Behavior, settings: EvalSettings,
                     blocks: int, mapper: Mapper,
                     task_weights: dict[str, float] | None = None) -> dict[str, float]:
    """:func:`~clae_sdk.steering.evaluate.evaluate_method`'s metrics of ``spec``, the
    evaluation split into at most ``blocks`` blocks run through ``mapper`` (e.g.
    :func:`~clae_sdk.runfile.ray_engine.ray_map`)."""
    from clae_sdk.sim.params import SimConfig

    steps = SimConfig(episode_seconds=settings.episode_seconds).episode_steps
    ranges = episode_blocks(settings, steps, blocks,
                            bool(getattr(behavior, "metrics_streamable", True)))
    calls = [(spec, behavior.name, dict(task_weights or {}), settings, r) for r in ranges]
    return combine_blocks(mapper(evaluate_block, calls))


def evaluate_spec_sharded(spec: MethodSpec, behavior: Behavior, settings: EvalSettings,
                          sweep_episodes: int, blocks: int, mapper: Mapper,
                          task_weights: dict[str, float] | None = None) -> dict[str, Any]:
    """:func:`~clae_sdk.steering.method_specs.evaluate_spec`'s result object of ``spec``
    (its ``progress`` off), the evaluation split by :func:`evaluate_sharded`: the method is
    built here (a missing ``alpha`` / ``eta`` swept, a linear probe fitted and saved), the
    blocks build it with that constant (and the saved probe)."""
    from clae_sdk.steering.method_specs import SweepSettings, build_method
    from clae_sdk.steering.table import method_result

    scenario = settings.scenario or behavior.scenario
    sweep = SweepSettings.beside(settings.seed, sweep_episodes, settings.batch, scenario,
                                 settings.num_drones, settings.episode_seconds, False)
    _, record = build_method(spec, behavior, settings.device, sweep)
    if spec.method in SWEPT:
        spec = replace(spec, activations=None, **{SWEPT[spec.method]: record[SWEPT[spec.method]]})
    metrics = evaluate_sharded(spec, behavior, settings, blocks, mapper, task_weights)
    return method_result(spec.method, behavior.name, scenario, settings.seed, metrics, record)


def local_map(fn: Callable[..., Any], calls: Sequence[tuple[Any, ...]]) -> list[Any]:
    """A :data:`Mapper` in this process, one call after another."""
    return [fn(*args) for args in calls]
