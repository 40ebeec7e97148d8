"""``clae telemetry watch|record|replay|plot|serve|router``: live swarm telemetry over zenoh."""

from __future__ import annotations

import json
import signal
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer
from rich import box
from rich.console import Console
from rich.live import Live
from rich.table import Table

from clae_sdk.errors import ClaeError
from clae_sdk.telemetry.options import (
    ConnectOption,
    ListenOption,
    ScoutingOption,
    ZenohConfigOption,
    ZenohModeOption,
    check_run_option,
    zenoh_options,
)
from clae_sdk.telemetry.session import listening_endpoints
from clae_sdk.telemetry.snapshot import SwarmSnapshot
from clae_sdk.telemetry.subscriber import TelemetrySubscriber

app = typer.Typer(help="Watch, record, replay, plot and serve live swarm telemetry (zenoh), "
                  "or run a zenoh router that links them.",
                  no_args_is_help=True)

RunOption = Annotated[str, typer.Option("--run", help="Run name to follow ('*': every run).")]
DurationOption = Annotated[float | None, typer.Option(
    "--duration", min=0.0, help="Stop after this many seconds (default: until Ctrl-C).")]
EnvOption = Annotated[int, typer.Option("--env", min=0, help="Env index to show.")]


def print_endpoints(session, connect: list[str] | None = None) -> list[str]:
    """Print ``zenoh: listening on <locators>`` (what the session really listens on: port 0
    resolved, ``[::]``/``0.0.0.0`` expanded) and the endpoints it connects to, on stderr."""
    endpoints = listening_endpoints(session)
    if endpoints:
        print(f"zenoh: listening on {' '.join(endpoints)}", file=sys.stderr, flush=True)
    else:
        print("zenoh: listening on no endpoint", file=sys.stderr, flush=True)
    if connect:
        print(f"zenoh: connecting to {' '.join(connect)}", file=sys.stderr, flush=True)
    return endpoints


@contextmanager
def _subscriber(run: str, config: Path | None, connect: list[str] | None,
                listen: list[str] | None, scouting: bool,
                mode: str | None = None) -> Iterator[TelemetrySubscriber]:
    """A subscriber on a fresh session; prints the endpoints it listens on (port 0 resolved)."""
    check_run_option(run, wildcard=True)
    options = zenoh_options(config, connect, listen, scouting, mode=mode, adminspace=True)
    sub = TelemetrySubscriber.open(options, run, queue_size=0)  # callbacks only
    try:
        print_endpoints(sub.session, connect)
        yield sub
    finally:
        sub.close()


@contextmanager
def _live_snapshot(run: str, zenoh_config: Path | None, connect: list[str] | None,
                   listen: list[str] | None, scouting: bool, mode: str | None = None):
    """A subscriber feeding a :class:`SwarmSnapshot`, primed with the retained world/config."""
    snapshot = SwarmSnapshot()
    with _subscriber(run, zenoh_config, connect, listen, scouting, mode) as sub:
        sub.on_message(snapshot.update)
        sub.fetch_retained()
        yield snapshot, sub


def _wait(duration: float | None, tick: float = 0.1, on_tick=None) -> None:
    """Sleep until ``duration`` passed, SIGTERM or Ctrl-C, calling ``on_tick()`` as it goes."""
    stop = []
    main = threading.current_thread() is threading.main_thread()  # signals: main thread only
    previous = signal.signal(signal.SIGTERM, lambda *_: stop.append(True)) if main else None
    end = None if duration is None else time.monotonic() + duration
    try:
        while not stop and (end is None or time.monotonic() < end):
            time.sleep(tick if end is None else max(0.0, min(tick, end - time.monotonic())))
            if on_tick is not None:
                on_tick()
    except KeyboardInterrupt:
        pass
    finally:
        if main:
            signal.signal(signal.SIGTERM, previous)


def _table(snapshot: SwarmSnapshot, sub: TelemetrySubscriber) -> Table:
    view = snapshot.view()
    rates = ", ".join(f"{kind} {rate:.0f}/s" for kind, rate in view["rates"].items()) or "-"
    table = Table(title="CLAE telemetry", box=box.SIMPLE_HEAD, pad_edge=False,
                  caption=f"rates: {rates} | invalid payloads: {sub.stats.invalid}")
    table.add_column("run/env/robot", no_wrap=True)
    for column in ("x", "y", "z", "speed", "goal", "edit", "coll", "Hz", "link"):
        table.add_column(column, justify="right", no_wrap=True)
    for r in view["robots"]:
        status = "[red]gone[/red]" if not r["alive"] else f"lost {r['lost']}" if r["lost"] \
            else "ok"
        table.add_row(f"{r['run']}/{r['env']}/cf{r['robot']}",
                      *(f"{v:.2f}" for v in r["pos"]), f"{r['speed']:.2f}",
                      f"{r['goal_distance']:.2f}", f"{r['edit']:.2f}",
                      f"[red]{r['collisions']}[/red]" if r["collision"] else str(r["collisions"]),
                      f"{r['rate']:.0f}", status)
    return table


@app.command()
def watch(
    run: RunOption = "*",
    duration: DurationOption = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the final view as JSON.")] = False,
    zenoh_config: ZenohConfigOption = None,
    connect: ConnectOption = None,
    listen: ListenOption = None,
    scouting: ScoutingOption = True,
    zenoh_mode: ZenohModeOption = None,
) -> None:
    """Show a live table of every robot: position, speed, goal distance, edit, collisions."""
    feed = _live_snapshot(run, zenoh_config, connect, listen, scouting, zenoh_mode)
    with feed as (snapshot, sub):
        if as_json:
            _wait(duration)
        else:
            with Live(_table(snapshot, sub), refresh_per_second=4, console=Console(),
                      vertical_overflow="visible") as live:
                _wait(duration, 0.25, lambda: live.update(_table(snapshot, sub)))
        view = snapshot.view() | {"invalid": sub.stats.invalid}
    if as_json:
        print(json.dumps(view))


@app.command()
def record(
    out: Annotated[Path, typer.Option("--out", help="JSON-lines file to append to.")],
    run: RunOption = "*",
    duration: DurationOption = None,
    zenoh_config: ZenohConfigOption = None,
    connect: ConnectOption = None,
    listen: ListenOption = None,
    scouting: ScoutingOption = True,
    zenoh_mode: ZenohModeOption = None,
) -> None:
    """Append every message to OUT, one flushed JSON line per message."""
    from clae_sdk.telemetry.recorder import TelemetryRecorder

    with TelemetryRecorder(out) as recorder:
        with _subscriber(run, zenoh_config, connect, listen, scouting, zenoh_mode) as sub:
            sub.on_message(recorder.write)
            sub.fetch_retained()
            print(f"recording to {out}", file=sys.stderr, flush=True)
            _wait(duration)
        print(f"recorded {recorder.count} messages to {out} "
              f"({sub.stats.invalid} invalid payloads skipped)", file=sys.stderr)


@app.command()
def replay(
    file: Annotated[Path, typer.Argument(help="A recording made by 'clae telemetry record'.")],
    speed: Annotated[float, typer.Option(
        min=0.0, help="Playback speed factor (2: twice as fast; 0: as fast as possible).")] = 1.0,
    run: Annotated[str | None, typer.Option(
        "--run", help="Republish under this run name instead of the recorded one.")] = None,
    delay: Annotated[float, typer.Option(
        min=0.0, help="Seconds to wait before the first message (peer discovery).")] = 0.5,
    zenoh_config: ZenohConfigOption = None,
    connect: ConnectOption = None,
    listen: ListenOption = None,
    scouting: ScoutingOption = True,
    zenoh_mode: ZenohModeOption = None,
) -> None:
    """Republish a recording with its recorded timing (scaled by --speed)."""
    from clae_sdk.telemetry.recorder import read_recording
    from clae_sdk.telemetry.replay import replay as replay_messages

    if not file.is_file():
        raise ClaeError(f"{file}: no such recording")
    if run is not None:
        check_run_option(run)
    session = zenoh_options(zenoh_config, connect, listen, scouting, mode=zenoh_mode,
                            adminspace=True).open()
    try:
        print_endpoints(session, connect)
        count = replay_messages(session, read_recording(file), speed=speed, run=run, delay=delay)
    finally:
        session.close()
    print(f"replayed {count} messages from {file}", file=sys.stderr)


@app.command()
def plot(
    file: Annotated[Path, typer.Argument(help="A recording made by 'clae telemetry record'.")],
    out: Annotated[Path, typer.Option("--out", help="PNG file to write.")],
    env: EnvOption = 0,
) -> None:
    """Draw a recording: top-down trajectories and speed / goal distance / edit over time."""
    from clae_sdk.telemetry.plot import plot_recording
    from clae_sdk.telemetry.recorder import read_recording

    if not file.is_file():
        raise ClaeError(f"{file}: no such recording")
    robots = plot_recording(read_recording(file), out, env=env)
    print(f"wrote {out} ({robots} robots)", file=sys.stderr)


@app.command()
def serve(
    port: Annotated[int, typer.Option(min=0, max=65535, help="HTTP port (0: any free).")] = 8765,
    host: Annotated[str, typer.Option(help="Interface to serve on.")] = "127.0.0.1",
    env: EnvOption = 0,
    run: RunOption = "*",
    duration: DurationOption = None,
    zenoh_config: ZenohConfigOption = None,
    connect: ConnectOption = None,
    listen: ListenOption = None,
    scouting: ScoutingOption = True,
    zenoh_mode: ZenohModeOption = None,
) -> None:
    """Serve a live top-down view of the swarm to a browser.

    Prints the zenoh endpoints it listens on and the page's address. A robot is alive while
    one of its records arrived in the last 2 s; its rate is measured from its step counter
    over the last 2 s."""
    from clae_sdk.telemetry.server import TelemetryServer

    feed = _live_snapshot(run, zenoh_config, connect, listen, scouting, zenoh_mode)
    with feed as (snapshot, sub):

        def extra() -> dict[str, int]:
            return {"invalid": sub.stats.invalid}

        with TelemetryServer(snapshot, host=host, port=port, env=env, extra=extra) as server:
            print(f"serving the live view on {server.url}", file=sys.stderr, flush=True)
            _wait(duration)


@app.command()
def router(
    listen: ListenOption = None,
    connect: ConnectOption = None,
    zenoh_config: ZenohConfigOption = None,
    scouting: ScoutingOption = True,
    duration: DurationOption = None,
) -> None:
    """Run a zenoh router (mode "router") that links the publishers and subscribers that
    connect to it (--connect ENDPOINT) until Ctrl-C.

    Join it in client mode (--zenoh-mode client); a peer works when what it talks to is a
    client (the router does not forward between two peers). Without --listen it listens
    on zenoh's router default, tcp/[::]:7447."""
    options = zenoh_options(zenoh_config, connect, listen, scouting, mode="router",
                            adminspace=True)
    session = options.open()
    try:
        endpoints = print_endpoints(session, connect)
        hint = f" (--connect {endpoints[0]})" if endpoints else ""
        print(f"zenoh router {session.zid()} running: connect publishers and subscribers to "
              f"it{hint}; Ctrl-C to stop", file=sys.stderr, flush=True)
        _wait(duration)
    finally:
        session.close()
    print("zenoh router stopped", file=sys.stderr, flush=True)
