"""Throughput of software Crazyflies under real cflib: N drones, two 100 Hz log blocks each.

The servers run in a child process (``clae hw sim``'s code, one reactor thread), the cflib
clients in this one, so each side's CPU is measured on its own::

    .venv/bin/python hw_bridge/bench/sitl_throughput.py --drones 8 --seconds 5
"""

from __future__ import annotations

import argparse
import logging
import os
import statistics
import subprocess
import sys
import threading
import time

import cflib.crtp
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.log import LogConfig
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie

TICKS = os.sysconf("SC_CLK_TCK")


def _cpu_seconds(pid: int) -> float:
    """utime + stime of a process, from /proc."""
    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / TICKS


def _connect(uri: str, timeout: float = 10.0) -> SyncCrazyflie:
    for _ in range(int(timeout / 0.2)):
        scf = SyncCrazyflie(uri, cf=Crazyflie())
        box: list[bool] = []

        def try_open(s: SyncCrazyflie = scf, b: list[bool] = box) -> None:
            try:
                s.open_link()
                b.append(True)
            except Exception:  # refused: the server is not up yet
                pass

        thread = threading.Thread(target=try_open, daemon=True)
        thread.start()
        thread.join(2.0)
        if box:
            scf.wait_for_params()
            return scf
        time.sleep(0.2)
    raise TimeoutError(f"no software Crazyflie at {uri}")


def main() -> None:
    """Run the benchmark and print one line per measurement."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drones", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--base-port", type=int, default=19900)
    args = parser.parse_args()
    argv = ["sim", "--drones", str(args.drones), "--base-port", str(args.base_port),
            "--seconds", str(args.seconds + 30)]
    code = f"from clae_hw.cli import hw_app; hw_app({argv!r})"
    server = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL)
    cflib.crtp.init_drivers()
    logging.getLogger("cflib").setLevel(logging.CRITICAL)  # refused tries while it starts
    links, arrivals = [], {}
    try:
        uris = [f"udp://127.0.0.1:{args.base_port + i}" for i in range(args.drones)]
        links = [_connect(uri) for uri in uris]
        configs = []
        for i, scf in enumerate(links):
            for name, variables in (("state", ["stateEstimate.x", "stateEstimate.y",
                                               "stateEstimate.z"]),
                                    ("edit", [f"claeEdit.p{j}" for j in range(6)])):
                config = LogConfig(name=name, period_in_ms=10)
                for var in variables:
                    config.add_variable(var, "float")
                stamps: list[int] = []
                arrivals[(i, name)] = stamps
                config.data_received_cb.add_callback(lambda ts, d, c, s=stamps: s.append(ts))
                scf.cf.log.add_config(config)
                configs.append(config)
        for config in configs:
            config.start()
        time.sleep(0.5)
        for stamps in arrivals.values():
            stamps.clear()
        server_cpu0, client_cpu0, t0 = _cpu_seconds(server.pid), time.process_time(), \
            time.monotonic()
        time.sleep(args.seconds)
        elapsed = time.monotonic() - t0
        server_cpu = (_cpu_seconds(server.pid) - server_cpu0) / elapsed
        client_cpu = (time.process_time() - client_cpu0) / elapsed
        counts = {k: len(v) for k, v in arrivals.items()}
        steps = [b - a for v in arrivals.values() for a, b in zip(v, v[1:], strict=False)]
        for config in configs:
            config.stop()
    finally:
        for scf in links:
            scf.close_link()
        server.terminate()
        server.wait(10)
    total = sum(counts.values())
    print(f"{args.drones} drones x 2 blocks x 100 Hz for {elapsed:.1f} s on "
          f"{os.cpu_count()} CPUs (load {os.getloadavg()[0]:.1f})")
    print(f"received {total / elapsed:.0f} packets/s of {200 * args.drones} requested; "
          f"per block {min(counts.values()) / elapsed:.1f}..{max(counts.values()) / elapsed:.1f}"
          f" Hz")
    print(f"timestamp step median {statistics.median(steps)} ms, "
          f"p99 {sorted(steps)[int(0.99 * len(steps))]} ms, max {max(steps)} ms")
    print(f"server process CPU {100 * server_cpu:.0f} % of one core, "
          f"cflib client process {100 * client_cpu:.0f} %")


if __name__ == "__main__":
    main()
