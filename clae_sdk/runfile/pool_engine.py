"""The local fallback without Ray: the engine's stages in a pool of worker processes."""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from multiprocessing import get_context

from clae_sdk.runfile.worker import StageJob, StageOutcome, execute_stage


class PoolExecutor:
    """``workers`` spawned processes on this machine (an :class:`~clae_sdk.runfile.engine.
    Executor`); a process that dies fails its stage (no retry)."""

    def __init__(self, workers: int):
        self.workers = workers
        self.pool: ProcessPoolExecutor | None = None

    def __enter__(self) -> PoolExecutor:
        self.pool = ProcessPoolExecutor(self.workers, mp_context=get_context("spawn"))
        return self

    def __exit__(self, *exc: object) -> None:
        assert self.pool is not None
        self.pool.shutdown(wait=True, cancel_futures=True)

    def submit(self, job: StageJob) -> Future:
        assert self.pool is not None, "use the executor in a with block"
        return self.pool.submit(execute_stage, job)

    def wait(self, handles: Sequence[Future]) -> list[Future]:
        done, _ = wait(handles, return_when=FIRST_COMPLETED)
        return [h for h in handles if h in done]

    def outcome(self, handle: Future) -> StageOutcome:
        return handle.result()

    def cancel(self, handles: Sequence[Future]) -> None:
        for handle in handles:
            handle.cancel()
