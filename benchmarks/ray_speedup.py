"""Ray speed-up: wall clock of the Ray engine with 1 and then 2 local Ray workers.

Two measurements, both worker counts in one run of this script so that their ratio is
meaningful (absolute times depend on the machine's load):

* ``clae reproduce velocity --quick`` with every stage a Ray task (a fresh local Ray
  started with ``num_cpus`` = the worker count, so at most that many stages at once; the
  start of Ray and of its worker processes is included);
* one evaluation of ``--episodes`` episodes (base policy, velocity, batches of
  ``--batch``, episodes of ``--seconds`` s), split into as many blocks as workers
  (:func:`clae_sdk.runfile.shard.evaluate_sharded`), checked equal to every digit to the
  one-process evaluation, which is timed too.

``--repeats`` rounds over the worker counts, interleaved; each count's fastest round is
reported. Writes the "Ray speed-up" section of docs/benchmarks.md (``--no-write`` to only print).

    python benchmarks/ray_speedup.py
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import ray
from doc_section import DOC, publish

from clae_sdk.device import torch_threads
from clae_sdk.plugins import get_registry
from clae_sdk.runfile.ray_engine import ray_map
from clae_sdk.runfile.reproduce import reproduce
from clae_sdk.runfile.shard import EvalSettings, evaluate_sharded
from clae_sdk.steering.evaluate import evaluate_method
from clae_sdk.steering.method_specs import MethodSpec, build_method

SECTION = "## Ray speed-up"


def parse() -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--episodes", type=int, default=1000)
    p.add_argument("--batch", type=int, default=250)
    p.add_argument("--seconds", type=float, default=2.0, help="episode length (s)")
    p.add_argument("--repeats", type=int, default=3,
                   help="rounds over the worker counts, interleaved; the fastest counts")
    p.add_argument("--no-write", action="store_true")
    return p.parse_args()


def timed_reproduce(workers: int, out: Path) -> float:
    ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    try:
        start = time.perf_counter()
        reproduce("velocity", out, quick=True, progress=False, echo=lambda _: None,
                  use_ray=True)
        return time.perf_counter() - start
    finally:
        ray.shutdown()


def timed_eval(workers: int, settings: EvalSettings, reference: dict[str, float]) -> float:
    behavior = get_registry().get("behaviors", "velocity")
    ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    try:
        start = time.perf_counter()
        result = evaluate_sharded(MethodSpec(method="base"), behavior, settings, workers,
                                  ray_map)
        seconds = time.perf_counter() - start
    finally:
        ray.shutdown()
    assert {k: repr(v) for k, v in result.items()} == {
        k: repr(v) for k, v in reference.items()}, "sharded evaluation differs"
    return seconds


def main() -> None:
    args = parse()
    load_before = os.getloadavg()[0]
    settings = EvalSettings(episodes=args.episodes, batch=args.batch,
                            episode_seconds=args.seconds)
    behavior = get_registry().get("behaviors", "velocity")
    base = build_method(MethodSpec(method="base"), behavior)[0]
    with torch_threads(1):
        evaluate_method(base, behavior, 2, batch=2, episode_seconds=0.1, progress=False)
        start = time.perf_counter()  # after a warm-up: plugins and torch loaded
        reference = evaluate_method(base, behavior, args.episodes, batch=args.batch,
                                    episode_seconds=args.seconds, progress=False)
    one_process = time.perf_counter() - start
    times: dict[int, list[tuple[float, float]]] = {w: [] for w in args.workers}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):  # interleaved, so that a change of load hits both
            for workers in args.workers:
                rep = timed_reproduce(workers, Path(tmp) / f"reproduce-{workers}-{r}")
                times[workers].append((rep, timed_eval(workers, settings, reference)))
    rows = [(w, min(t[0] for t in ts), min(t[1] for t in ts)) for w, ts in times.items()]
    rep1, ev1 = rows[0][1], rows[0][2]

    def samples(w: int, k: int) -> str:
        return ", ".join(f"{t[k]:.1f}" for t in times[w])

    lines = [
        SECTION, "",
        f"Local Ray ({ray.__version__}) on this machine ({os.cpu_count()} CPU cores, shared "
        f"with other jobs and loaded while measured: load average {load_before:.1f} at the "
        f"start, {os.getloadavg()[0]:.1f} at the end), `num_cpus` = the worker count. "
        "`reproduce`: `clae reproduce velocity --quick` with every stage a Ray task (Ray's "
        "start included). `eval`: one evaluation of the base policy on velocity, "
        f"{args.episodes} episodes of {args.seconds:g} s in batches of {args.batch}, split "
        "into one block per worker (`clae_sdk/runfile/shard.py`), equal to the "
        f"one-process evaluation to every digit; in this process without Ray (one torch "
        f"thread) it took {one_process:.1f} s. {args.repeats} rounds over the worker "
        "counts, interleaved; the table gives each count's fastest round (all rounds in "
        "brackets) and the ratios of those, all within this one run: the absolute times "
        "move with the load.", "",
        "| workers | reproduce (s) | speed-up | eval (s) | speed-up |",
        "| ---: | ---: | ---: | ---: | ---: |",
        *(f"| {w} | {r:.1f} ({samples(w, 0)}) | {rep1 / r:.2f}x | {e:.1f} ({samples(w, 1)}) "
          f"| {ev1 / e:.2f}x |" for w, r, e in rows),
        "", f"Command: `python benchmarks/ray_speedup.py --repeats {args.repeats}`", "",
    ]
    publish("\n".join(lines), SECTION, None if args.no_write else DOC)


if __name__ == "__main__":
    main()
