"""``clae hw``: the hardware bridge's commands; ``clae hw sim`` runs software Crazyflies."""

from __future__ import annotations

import signal
import threading
import time

import typer

hw_app = typer.Typer(help="Crazyflie hardware bridge: software Crazyflies for cflib.",
                     no_args_is_help=True)


@hw_app.callback()
def _hw() -> None:
    """Crazyflie hardware bridge: software Crazyflies for cflib."""


@hw_app.command("sim")
def sim(
    drones: int = typer.Option(1, "--drones", "-n", min=1, help="How many Crazyflies."),
    base_port: int = typer.Option(19850, help="UDP port of drone 0; drone i is on base + i."),
    host: str = typer.Option("127.0.0.1", help="Address to serve on."),
    loss: float = typer.Option(0.0, min=0.0, max=1.0,
                               help="Drop each packet, both ways, with this probability."),
    latency_ms: float = typer.Option(0.0, min=0.0, help="Delay every outgoing packet (ms)."),
    seed: int = typer.Option(0, help="Seed of the loss draws (drone i uses seed + i)."),
    spacing: float = typer.Option(0.5, help="Start x of drone i is spacing * i (m)."),
    seconds: float = typer.Option(0.0, min=0.0, help="Stop after this long (0: until Ctrl-C)."),
) -> None:
    """Run N software Crazyflies (HoverModel) that cflib reaches at udp://HOST:BASE+i."""
    from clae_hw.sitl.swarm import SoftSwarm

    with SoftSwarm(drones, base_port, host, loss=loss, latency_ms=latency_ms, seed=seed,
                   spacing=spacing) as swarm:
        for line in swarm.tocs.warnings:
            typer.echo(f"warning: {line}", err=True)
        typer.echo(f"{len(swarm)} software Crazyflie(s), {len(swarm.tocs.params)} params, "
                   f"{len(swarm.tocs.logs)} log variables; loss {loss:g}, latency "
                   f"{latency_ms:g} ms")
        for uri in swarm.uris:
            typer.echo(uri)
        typer.echo("Ctrl-C stops." if seconds == 0 else f"running for {seconds:g} s")
        stop = threading.Event()
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, lambda *_: stop.set())
        deadline = time.monotonic() + seconds if seconds > 0 else None
        try:
            while not stop.wait(0.2):
                if deadline is not None and time.monotonic() >= deadline:
                    break
        except KeyboardInterrupt:
            pass
        cpu = swarm.reactor.cpu_seconds
        typer.echo(f"stopped; log packets sent: {sum(s.stats['log_data'] for s in swarm)}, "
                   f"reactor CPU {cpu:.2f} s")
