"""Telemetry overhead on a real evaluation: ``evaluate_policy`` with publishing off and on.

Runs deterministic evaluations of the expert pilot (8 robots, env 0 published every
100 Hz control step) in interleaved repetitions, with a subscriber process recording
everything on loopback, and prints the median wall time per mode and the overhead.

    python benchmarks/eval_telemetry_overhead.py [--episodes 64] [--seconds 5] [--reps 5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from telemetry_throughput import spawn  # noqa: E402

from clae_sdk.eval import evaluate_policy  # noqa: E402
from clae_sdk.plugins import get  # noqa: E402
from clae_sdk.telemetry import TelemetryPublisher, listening_endpoints, loopback_options  # noqa: E402
from clae_sdk.telemetry.sim_stream import SimTelemetry  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=64)
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--reps", type=int, default=5)
    args = parser.parse_args()
    torch.set_num_threads(1)
    policy = get("policies", "expert").load()
    session = loopback_options(listen=["tcp/127.0.0.1:0"]).open()
    watcher = spawn("subscribe", listening_endpoints(session)[0], stdin=subprocess.PIPE)
    assert watcher.stdout.readline().strip() == "ready"
    modes = {"off": None, "json": "json", "binary": "binary"}
    pubs = {m: TelemetryPublisher(session, f"eval-{m}", encoding=e) for m, e in modes.items() if e}
    for pub in pubs.values():
        pub.wait_for_subscribers(10.0)
    times: dict[str, list[float]] = {m: [] for m in modes}
    for rep in range(args.reps):
        order = list(modes)[rep % 3:] + list(modes)[:rep % 3]
        for mode in order:
            stream = SimTelemetry(pubs[mode]) if mode in pubs else None
            start = time.perf_counter()
            evaluate_policy(policy, episodes=args.episodes, batch=args.episodes,
                            episode_seconds=args.seconds, progress=False, telemetry=stream)
            times[mode].append(time.perf_counter() - start)
    for pub in pubs.values():
        pub.close()
    watcher.stdin.write("stop\n")
    watcher.stdin.flush()
    watcher.communicate(timeout=30)
    session.close()
    median = {m: statistics.median(v) for m, v in times.items()}
    steps = round(args.seconds * 100)
    print(json.dumps({
        "episodes_per_batch": args.episodes, "control_steps": steps,
        "median_seconds": {m: round(v, 3) for m, v in median.items()},
        "overhead_pct": {m: round(100 * (median[m] / median["off"] - 1), 1) for m in pubs},
        "published_states": {m: p.stats.published for m, p in pubs.items()},
        "dropped": {m: p.stats.dropped for m, p in pubs.items()},
    }, indent=2))


if __name__ == "__main__":
    main()
