"""Telemetry benchmark: loopback throughput and latency between two processes, and the cost of
publishing on an episode loop of 8 robots.

    .venv/bin/python benchmarks/telemetry_throughput.py            # full run (~1 min)
    .venv/bin/python benchmarks/telemetry_throughput.py --quick    # smoke run

1. Throughput: a child process floods STEPS steps of 8 robots through a TelemetryPublisher
   (queue large enough not to drop); this process subscribes and counts. Messages/s is
   measured at the subscriber, first to last message.
2. Latency: the child publishes 8 robots at 100 Hz for 3 s and reports when it called
   ``publish_step``; this process notes when each message arrived (same host clock).
   One-way latency = arrival - call: queue, encode, zenoh, decode and dispatch included.
3. Overhead: an episode loop of 1 env x 8 robots, one 100 Hz control step per iteration, run
   as fast as possible, without telemetry and with it (JSON and binary; every step, and
   capped at 100 steps per wall second = 8 robots x 100 Hz), once while a subscriber
   process on the same machine receives everything and once with no subscriber. Modes run
   in interleaved chunks of 25 steps; the output compares their median and 10th-percentile
   wall time per step and their process CPU time per step (CPU time and the low percentile
   are less sensitive to other load on a shared machine). Then the same loop paced in real
   time at 100 Hz (8 robots x 100 Hz exactly): the CPU time per step of this process (all
   threads, zenoh's included) with and without telemetry. The loop steps the real
   simulator (``clae_sdk.sim``) with random actions when it imports; otherwise a comparable
   torch workload (the output says which).
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

from clae_sdk.telemetry import (
    TelemetryPublisher,
    TelemetrySubscriber,
    listening_endpoints,
    loopback_options,
)

ROBOTS = 8
LATENTS = 4


def step_arrays(step: int) -> dict[str, np.ndarray]:
    """A synthetic step of 8 robots (for the throughput and latency parts)."""
    pos = np.random.default_rng(step).uniform(-4, 4, (ROBOTS, 3))
    return {"pos": pos, "vel": pos * 0.1, "goal": -pos, "thrusts": np.full((ROBOTS, 4), 0.3),
            "gains": np.full((ROBOTS, LATENTS), 1.5), "offsets": np.zeros((ROBOTS, LATENTS)),
            "latents": np.arange(LATENTS), "collision": np.zeros(ROBOTS, bool)}


# ------------------------------------------------------------------------ child processes
def child_publish(endpoint: str, mode: str, encoding: str, steps: int) -> None:
    steps_data = [step_arrays(i) for i in range(100)]
    with TelemetryPublisher.open(loopback_options(connect=[endpoint]), "bench",
                                 encoding=encoding, queue_size=steps + 10) as pub:
        pub.wait_for_subscribers(10.0)
        time.sleep(0.2)
        sent = []
        start = time.perf_counter()
        for i in range(steps):
            if mode == "paced":
                wait = start + i / 100 - time.perf_counter()
                if wait > 0:
                    time.sleep(wait)
            sent.append(time.time())
            pub.publish_step(i * 0.01, steps_data[i % 100])
        enqueue_seconds = time.perf_counter() - start
    print(json.dumps({"sent": sent, "enqueue_seconds": enqueue_seconds,
                      "published": pub.stats.published, "dropped": pub.stats.dropped}))


def child_subscribe(endpoint: str) -> None:
    count = [0]
    with TelemetrySubscriber.open(loopback_options(connect=[endpoint]), queue_size=0) as sub:
        sub.on_state(lambda msg: count.__setitem__(0, count[0] + 1))
        print("ready", flush=True)
        sys.stdin.readline()  # run until the parent says stop
    print(json.dumps({"received": count[0]}), flush=True)


def spawn(*args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, __file__, "--child", *args], text=True,
                            stdout=subprocess.PIPE, **kwargs)


# ------------------------------------------------------------------------------ parts
def throughput(encoding: str, steps: int) -> dict:
    listen = loopback_options(listen=["tcp/127.0.0.1:0"]).open()
    arrivals: list[float] = []
    sub = TelemetrySubscriber(listen, queue_size=0)
    sub.on_state(lambda msg: arrivals.append(msg.received))
    child = spawn("publish", listening_endpoints(listen)[0], "flood", encoding, str(steps))
    report = json.loads(child.communicate(timeout=300)[0])
    time.sleep(0.5)
    sub.close()
    listen.close()
    span = arrivals[-1] - arrivals[0]
    return {"encoding": encoding, "messages": ROBOTS * steps, "received": len(arrivals),
            "received_per_s": (len(arrivals) - 1) / span,
            "publisher_enqueue_steps_per_s": steps / report["enqueue_seconds"]}


def latency(encoding: str, seconds: float) -> dict:
    listen = loopback_options(listen=["tcp/127.0.0.1:0"]).open()
    arrivals: list[tuple[int, float]] = []
    sub = TelemetrySubscriber(listen, queue_size=0)
    sub.on_state(lambda msg: arrivals.append((msg.payload["seq"], msg.received)))
    steps = int(seconds * 100)
    child = spawn("publish", listening_endpoints(listen)[0], "paced", encoding, str(steps))
    report = json.loads(child.communicate(timeout=300)[0])
    time.sleep(0.3)
    sub.close()
    listen.close()
    delays = np.array([received - report["sent"][seq] for seq, received in arrivals]) * 1e6
    return {"encoding": encoding, "messages": len(delays), "expected": ROBOTS * steps,
            "median_us": float(np.median(delays)), "p99_us": float(np.percentile(delays, 99)),
            "max_us": float(delays.max())}


class EpisodeLoop:
    """One env of 8 robots stepped at 100 Hz sim time, as fast as the machine allows."""

    def __init__(self):
        self.gains = torch.full((ROBOTS, LATENTS), 1.5)
        self.offsets = torch.zeros(ROBOTS, LATENTS)
        self.latents = torch.arange(LATENTS)
        self.gen = torch.Generator().manual_seed(0)
        try:
            from clae_sdk.sim.core import Simulator

            self.sim = Simulator(num_envs=1, num_drones=ROBOTS, noise=False, seed=0)
            self.kind = "clae_sdk.sim.Simulator rollout (1 env x 8 drones, eager, random actions)"
        except Exception as exc:  # the simulator is not ready: comparable torch work
            self.sim = None
            self.kind = f"torch stand-in workload (simulator unavailable: {exc})"
            self.net = torch.nn.Sequential(torch.nn.Linear(40, 64), torch.nn.Tanh(),
                                           torch.nn.Linear(64, 4))
            self.state = torch.zeros(ROBOTS, 3)

    def run(self, steps: int, pub: TelemetryPublisher | None,
            period: float | None = None) -> float:
        """Seconds for ``steps`` control steps (publishing each one when ``pub`` is given),
        one step every ``period`` seconds of wall time if given (a real-time loop)."""
        start = time.perf_counter()
        for step in range(steps):
            if period is not None:
                wait = start + step * period - time.perf_counter()
                if wait > 0:
                    time.sleep(wait)
            actions = torch.rand(1, ROBOTS, 4, generator=self.gen) * 2 - 1
            if self.sim is not None:
                self.sim.step(actions)
                s = self.sim.state
                drones = {"pos": s.pos[0], "vel": s.vel[0], "goal": s.goals[0],
                          "collision": s.new_collision[0]}
                t = float(s.time[0])
            else:
                with torch.no_grad():
                    for _ in range(20):
                        self.net(torch.randn(ROBOTS, 40, generator=self.gen))
                self.state = self.state + 0.01 * actions[0, :, :3]
                drones = {"pos": self.state, "vel": actions[0, :, :3],
                          "goal": torch.zeros(ROBOTS, 3)}
                t = step * 0.01
            if pub is not None and pub.due():  # skip gathering arrays the rate would drop
                pub.publish_step(t, drones | {"thrusts": (actions[0] + 1) / 2,
                                              "gains": self.gains, "offsets": self.offsets,
                                              "latents": self.latents})
        return time.perf_counter() - start


MODES = {"off": None, "json": ("json", None), "binary": ("binary", None),
         "json @100Hz": ("json", 100.0), "binary @100Hz": ("binary", 100.0)}


def overhead(chunks: int, with_subscriber: bool, chunk_steps: int = 25) -> dict:
    """Seconds per step of each mode, measured in interleaved chunks (the load drifts)."""
    torch.set_num_threads(1)
    listen = loopback_options(listen=["tcp/127.0.0.1:0"]).open()
    watcher = None
    if with_subscriber:
        watcher = spawn("subscribe", listening_endpoints(listen)[0], stdin=subprocess.PIPE)
        assert watcher.stdout.readline().strip() == "ready"
    loop = EpisodeLoop()
    loop.run(200, None)  # warm up
    publishers = {mode: TelemetryPublisher(listen, f"overhead-{i}", encoding=spec[0],
                                           rate_hz=spec[1])
                  for i, (mode, spec) in enumerate(MODES.items()) if spec is not None}
    for pub in publishers.values():
        if with_subscriber:
            pub.wait_for_subscribers(10.0)
    names = list(MODES)
    wall: dict[str, list[float]] = {mode: [] for mode in names}
    cpu: dict[str, list[float]] = {mode: [] for mode in names}
    for chunk in range(chunks):  # rotate the order so drifts in machine load hit every mode
        for mode in names[chunk % len(names):] + names[:chunk % len(names)]:
            start = time.process_time()
            wall[mode].append(loop.run(chunk_steps, publishers.get(mode)) / chunk_steps)
            cpu[mode].append((time.process_time() - start) / chunk_steps)
    paced = {}  # a real-time 100 Hz loop: CPU per step, all threads of this process
    for mode in ("off", "json", "binary"):
        start = time.process_time()
        loop.run(chunks * 5, publishers.get(mode), period=0.01)
        paced[mode] = (time.process_time() - start) / (chunks * 5)
    for pub in publishers.values():
        pub.close()
    stats = {mode: vars(pub.stats).copy() for mode, pub in publishers.items()}
    received = None
    if watcher is not None:
        watcher.stdin.write("stop\n")
        watcher.stdin.flush()
        received = json.loads(watcher.communicate(timeout=30)[0].strip().splitlines()[-1])
    listen.close()
    summaries = {"wall median": (wall, statistics.median),
                 "wall p10": (wall, lambda v: float(np.percentile(v, 10))),
                 "process cpu median": (cpu, statistics.median)}
    result = {"loop": loop.kind, "subscriber_process": with_subscriber,
              "steps_per_mode": chunks * chunk_steps}
    for label, (samples, summary) in summaries.items():
        per_mode = {m: summary(v) for m, v in samples.items()}
        result[f"us_per_step ({label})"] = {m: round(v * 1e6, 1) for m, v in per_mode.items()}
        result[f"overhead_pct ({label})"] = {
            m: round(100 * (per_mode[m] / per_mode["off"] - 1), 1) for m in names if m != "off"}
    result["real-time 100 Hz loop: process cpu us per step"] = {
        m: round(v * 1e6, 1) for m, v in paced.items()}
    result["real-time 100 Hz loop: added cpu as % of the 10 ms step period"] = {
        m: round(100 * (paced[m] - paced["off"]) / 0.01, 1) for m in ("json", "binary")}
    result["real-time 100 Hz loop: added cpu as % of the loop's own cpu"] = {
        m: round(100 * (paced[m] / paced["off"] - 1), 1) for m in ("json", "binary")}
    return result | {"publisher_stats": stats,
                     "watcher_received": received and received["received"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="small sizes, for a smoke run")
    parser.add_argument("--json", type=Path, help="also write the results to this file")
    args = parser.parse_args()
    flood, seconds, chunks = (500, 1.0, 8) if args.quick else (5000, 3.0, 80)
    results = {"machine": f"{platform.machine()}, {platform.python_version()}, "
                          f"{__import__('os').cpu_count()} CPUs",
               "throughput": [throughput(enc, flood) for enc in ("json", "binary")],
               "latency": [latency(enc, seconds) for enc in ("json", "binary")],
               "overhead": [overhead(chunks, with_subscriber=True),
                            overhead(chunks, with_subscriber=False)]}
    print(json.dumps(results, indent=2))
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")


if __name__ == "__main__":
    if sys.argv[1:2] == ["--child"]:
        {"publish": lambda a: child_publish(a[0], a[1], a[2], int(a[3])),
         "subscribe": lambda a: child_subscribe(a[0])}[sys.argv[2]](sys.argv[3:])
    else:
        main()
