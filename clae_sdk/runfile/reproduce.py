"""``clae reproduce BEHAVIOR``: the shipped run files of a paper table, run in order.

``clae_sdk/artifacts/runs/<behavior>/`` holds one run file per method and
``reproduce.toml``, whose ``runs`` lists them in order (file stems). Each runs into
``OUT/<stem>``; the first one makes the activations, SAE and probe, and the later ones
name them with ``path = "../<first>/..."``. Every file is checked before the first
stage starts. An optional ``[curves]`` table groups runs for the learning-curve figures
(``group = ["run", ...]``, see :mod:`clae_sdk.runfile.figures`).

An optional ``jobs`` (default 1) lets that many stages go at once on the engine's workers
(:mod:`clae_sdk.runfile.engine`: Ray tasks, or a local process pool without Ray), each at
its run's ``run.threads``: the first run's shared stages (collect, SAE, probe) come
first, then every run's other stages, in order as workers come free. A run trains the
same weights either way; only the wall clock changes.
"""

from __future__ import annotations

from pathlib import Path

from clae_sdk.errors import ClaeError, RunFileError
from clae_sdk.runfile.config import RunConfig
from clae_sdk.runfile.context import RunPaths
from clae_sdk.runfile.engine import Invocation
from clae_sdk.runfile.load import load_run_config, read_toml
from clae_sdk.runfile.pipeline import Echo, run_pipeline

RUNS_DIR = Path(__file__).resolve().parent.parent / "artifacts" / "runs"
MANIFEST = "reproduce.toml"
SHARED_STAGES = ("collect", "sae", "probe")
"""The first run's stages that the later runs reuse."""


def shipped_behaviors() -> list[str]:
    """Names with shipped run files, in the order ``clae reproduce all`` runs them: the
    paper's tables (velocity, formation, stealth), then the others (``ablations``, which
    reuses the formation run) by name."""
    from clae_sdk.steering.table import TABLE_LETTERS

    names = [p.parent.name for p in RUNS_DIR.glob(f"*/{MANIFEST}")]
    order = list(TABLE_LETTERS)
    return sorted(names, key=lambda n: (order.index(n) if n in order else len(order), n))


def manifest_title(behavior: str) -> str | None:
    """The table title ``reproduce.toml`` gives (``title``), if any."""
    title = read_toml(RUNS_DIR / behavior / MANIFEST).get("title")
    return title if isinstance(title, str) else None


def shipped_runs(behavior: str) -> list[Path]:
    """The run files of ``behavior``, in the order its manifest gives."""
    manifest = RUNS_DIR / behavior / MANIFEST
    if not manifest.is_file():
        raise ClaeError(f"no shipped runs for {behavior!r}; available: "
                        f"{', '.join(shipped_behaviors()) or '(none)'}")
    names = read_toml(manifest).get("runs")
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names) or not names:
        raise RunFileError(str(manifest), "runs", "expected a list of run-file stems")
    paths = [manifest.parent / f"{name}.toml" for name in names]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise RunFileError(str(manifest), "runs", f"no such run file: {', '.join(missing)}")
    return paths


def manifest_curves(behavior: str) -> dict[str, list[str]] | None:
    """The manifest's learning-curve groups (``[curves]``), each naming runs it lists."""
    manifest = RUNS_DIR / behavior / MANIFEST
    data = read_toml(manifest)
    curves, runs = data.get("curves"), data.get("runs") or []
    if curves is None:
        return None
    if not isinstance(curves, dict):
        raise RunFileError(str(manifest), "curves", "expected a table of run-name lists")
    for group, names in curves.items():
        bad = names if not isinstance(names, list) else [n for n in names if n not in runs]
        if bad or not names:
            raise RunFileError(str(manifest), f"curves.{group}", f"expected a list of the "
                               f"runs {runs}; got {names!r}")
    return curves


def manifest_jobs(behavior: str) -> int:
    """How many runs ``reproduce.toml`` lets go at once (``jobs``, default 1)."""
    manifest = RUNS_DIR / behavior / MANIFEST
    jobs = read_toml(manifest).get("jobs", 1)
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise RunFileError(str(manifest), "jobs", f"expected an integer >= 1, got {jobs!r}")
    return jobs


def load_runs(behavior: str, out: Path, quick: bool = False) -> list[RunConfig]:
    """Every shipped run of ``behavior``, checked, each into ``out/<stem>``."""
    return [load_run_config(path, out=out / path.stem, quick=quick)
            for path in shipped_runs(behavior)]


def reproduce(behavior: str, out: Path, quick: bool = False, resume: bool = False,
              progress: bool = True, echo: Echo = print, docs: Path | None = None,
              jobs: int | None = None, ray: str | None = None, use_ray: bool = False
              ) -> list[Path]:
    """Run every shipped run of ``behavior``, at most ``jobs`` stages at once (default: the
    manifest's; with ``use_ray``, as many as the cluster at ``ray`` takes), then draw its
    figures into ``out/figures`` (copied into ``docs`` as ``<behavior>_<name>.png`` if
    given); the result files of all their methods."""
    from clae_sdk.runfile.figures import copy_figures, reproduce_figures

    configs = load_runs(behavior, Path(out), quick)
    if jobs is None and not use_ray:
        jobs = manifest_jobs(behavior)
    if jobs is not None and jobs < 1:
        raise ClaeError(f"jobs must be >= 1, got {jobs}")
    if jobs == 1 and not use_ray:
        for cfg in configs:
            run_pipeline(cfg, resume=resume, progress=progress, echo=echo)
    else:
        run_at_once(configs, jobs, resume, progress, echo, ray, use_ray)
    results = [RunPaths(Path(cfg.run.out)).eval(m) for cfg in configs for m in cfg.eval.methods]
    figures = reproduce_figures(behavior, configs, Path(out), progress=progress,
                                curves=manifest_curves(behavior))
    echo(f"figures: {', '.join(str(f) for f in figures) or 'none'}")
    if docs is not None and figures:
        copied = copy_figures(figures, behavior, docs)
        echo(f"copied into {docs}: {', '.join(p.name for p in copied)}")
    return results


def shared_first(configs: list[RunConfig], resume: bool) -> list[Invocation]:
    """The first run's shared stages, then every run after them (the first one resumed)."""
    first, *rest = configs
    return [Invocation(first, resume, SHARED_STAGES), Invocation(first, True, after=(0,)),
            *(Invocation(cfg, resume, after=(0,)) for cfg in rest)]


def run_at_once(configs: list[RunConfig], jobs: int | None, resume: bool, progress: bool,
                echo: Echo, ray: str | None = None, use_ray: bool = False) -> None:
    """The first run's shared stages, then every run's other stages, on the engine's
    workers (:mod:`clae_sdk.runfile.engine`: Ray tasks on ``ray`` if ``use_ray`` or Ray is
    installed, else a local process pool), at most ``jobs`` stages at once."""
    from clae_sdk.runfile.engine import make_executor, run_invocations

    echo(f"{len(configs)} runs, {jobs or 'as many as the workers take'} stage(s) at a time: "
         f"{', '.join(c.run.name for c in configs)}")
    with make_executor(ray, jobs, use_ray) as executor:
        run_invocations(shared_first(configs, resume), executor, jobs, echo, progress)
