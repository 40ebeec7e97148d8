"""Ray as the engine's workers: every stage a Ray task (``pip install 'clae-sdk[ray]'``).

A stage asks for ``run.threads`` CPUs (at least one) and, for ``run.device = "cuda"`` (or
``"auto"`` on a cluster with GPUs), one GPU. A task whose worker dies is run again by Ray
(``MAX_RETRIES``): the stage's outputs are written atomically, so the retry starts from
what the dead attempt left trusted, i.e. nothing of its own stage. An evaluation of more
than one simulator batch is split into blocks (:mod:`~clae_sdk.runfile.shard`), one per
worker the cluster has room for (its CPUs over ``run.threads``), each a Ray task with the
stage's resources, spread over the nodes; a stage on a GPU is not split (its task keeps its
GPU while it waits). Ray is imported only here, and only when used.
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

from clae_sdk.errors import ClaeError
from clae_sdk.runfile.worker import StageJob, StageOutcome, execute_stage

MAX_RETRIES = 3
"""How often Ray runs a stage again whose worker died (not one that raised)."""
RAY_EXTRA = "pip install 'clae-sdk[ray]'"


def ray_installed() -> bool:
    """Whether Ray is installed (a directory named ``ray`` on the path, a namespace package,
    is not Ray)."""
    spec = importlib.util.find_spec("ray")
    return spec is not None and spec.origin not in (None, "namespace")


def import_ray() -> Any:
    """The ``ray`` module, or a :class:`ClaeError` naming the extra that installs it."""
    if not ray_installed():
        raise ClaeError(f"--ray needs Ray, which is not installed: {RAY_EXTRA}")
    import ray

    return ray


def connect(address: str | None) -> bool:
    """``ray.init(address)`` unless this process is connected already (None: start a
    new local Ray, never one found running); whether this call connected (so should shut
    down)."""
    ray = import_ray()
    if ray.is_initialized():
        return False
    ray.init(address=address or "local", include_dashboard=False, log_to_driver=True,
             configure_logging=False)
    return True


def stage_resources(job: StageJob, cluster_gpus: float) -> dict[str, float]:
    """The Ray resources ``job``'s stage asks for."""
    device = job.cfg.run.device
    gpus = 1.0 if device == "cuda" or (device == "auto" and cluster_gpus > 0) else 0.0
    return {"num_cpus": float(max(1, job.cfg.run.threads)), "num_gpus": gpus}


def eval_blocks(resources: dict[str, float], cluster_cpus: float) -> int:
    """How many blocks a stage asking for ``resources`` splits an evaluation into: one per
    worker of its size the cluster's CPUs hold, one on a GPU."""
    if resources["num_gpus"] > 0:
        return 1
    return max(1, int(cluster_cpus // resources["num_cpus"]))


def execute_on_ray(job: StageJob, blocks: int, resources: dict[str, float]) -> StageOutcome:
    """:func:`~clae_sdk.runfile.worker.execute_stage` in a Ray task, an evaluation split
    into at most ``blocks`` block tasks asking for ``resources``."""
    return execute_stage(job, blocks, partial(ray_map, **resources) if blocks > 1 else None)


class RayExecutor:
    """Stages as Ray tasks on the cluster at ``address`` (an
    :class:`~clae_sdk.runfile.engine.Executor`)."""

    def __init__(self, address: str | None = None):
        self.address = address
        self.owned = False
        self.gpus = 0.0
        self.cpus = 1.0

    def __enter__(self) -> RayExecutor:
        self.owned = connect(self.address)
        resources = import_ray().cluster_resources()
        self.gpus = float(resources.get("GPU", 0.0))
        self.cpus = float(resources.get("CPU", 1.0))
        return self

    def __exit__(self, *exc: object) -> None:
        if self.owned:
            import_ray().shutdown()

    def submit(self, job: StageJob) -> Any:
        ray = import_ray()
        resources = stage_resources(job, self.gpus)
        task = ray.remote(execute_on_ray).options(
            name=f"{job.run}:{job.stage}", max_retries=MAX_RETRIES, retry_exceptions=False,
            **resources)
        return task.remote(job, eval_blocks(resources, self.cpus), resources)

    def wait(self, handles: Sequence[Any]) -> list[Any]:
        done, _ = import_ray().wait(list(handles), num_returns=1)
        return done

    def outcome(self, handle: Any) -> StageOutcome:
        return import_ray().get(handle)

    def cancel(self, handles: Sequence[Any]) -> None:
        ray = import_ray()
        for handle in handles:
            ray.cancel(handle, force=True)


def ray_map(fn: Callable[..., Any], calls: Sequence[tuple[Any, ...]], num_cpus: float = 1.0,
            num_gpus: float = 0.0) -> list[Any]:
    """``[fn(*args) for args in calls]``, each call a Ray task (spread over the nodes,
    retried if its worker dies), the results in order."""
    ray = import_ray()
    task = ray.remote(fn).options(num_cpus=num_cpus, num_gpus=num_gpus,
                                  max_retries=MAX_RETRIES, scheduling_strategy="SPREAD")
    refs = [task.remote(*args) for args in calls]
    try:
        return ray.get(refs)
    except KeyboardInterrupt:
        for ref in refs:
            ray.cancel(ref, force=True)
        raise
