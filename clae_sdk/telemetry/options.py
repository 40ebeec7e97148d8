"""The opt-in telemetry flags of episode-running commands, and the publisher they describe.

Add them to a typer command with :func:`with_telemetry_options` and build the publisher
with :func:`build_publisher`::

    @app.command()
    @with_telemetry_options
    def evaluate(episodes: int = 10, *, telemetry: TelemetryOptions) -> None:
        pub = build_publisher(telemetry, config={"episodes": episodes})  # None when off
"""

from __future__ import annotations

import functools
import inspect
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import typer

from clae_sdk.errors import ClaeError
from clae_sdk.telemetry.keys import check_run
from clae_sdk.telemetry.publisher import TelemetryPublisher
from clae_sdk.telemetry.schema import ENCODINGS
from clae_sdk.telemetry.session import ZenohOptions

PANEL = "Telemetry"

# Zenoh network options, shared by publishers and the ``clae telemetry`` commands.
ZenohConfigOption = Annotated[Path | None, typer.Option(
    "--zenoh-config", help="Zenoh JSON5/YAML config file (read first).", rich_help_panel=PANEL)]
ConnectOption = Annotated[list[str] | None, typer.Option(
    "--connect", help="Zenoh endpoint to connect to, e.g. tcp/10.0.0.2:7447 (repeatable).",
    rich_help_panel=PANEL)]
ListenOption = Annotated[list[str] | None, typer.Option(
    "--listen", help="Zenoh endpoint to listen on, e.g. tcp/0.0.0.0:7447 (repeatable).",
    rich_help_panel=PANEL)]
ScoutingOption = Annotated[bool, typer.Option(
    "--scouting/--no-scouting", help="Find peers by multicast and gossip scouting.",
    rich_help_panel=PANEL)]
ZENOH_MODES = ("peer", "client")
ZenohModeOption = Annotated[str | None, typer.Option(
    "--zenoh-mode", help="Zenoh mode: peer (default) or client (through a router: "
    "'clae telemetry router').", metavar="peer|client", rich_help_panel=PANEL)]


def zenoh_options(config: Path | None, connect: list[str] | None, listen: list[str] | None,
                  scouting: bool = True, *, mode: str | None = None,
                  adminspace: bool = False) -> ZenohOptions:
    """The :class:`ZenohOptions` of the shared zenoh flags (``mode``, ``adminspace``: as
    :class:`ZenohOptions` takes them); ``ClaeError`` naming ``--zenoh-mode`` for a mode
    other than peer, client or router."""
    if mode is not None and mode not in (*ZENOH_MODES, "router"):
        raise ClaeError(f"--zenoh-mode {mode!r}: use one of {', '.join(ZENOH_MODES)}")
    return ZenohOptions(config_file=config, connect=list(connect or []),
                        listen=list(listen or []), scouting=scouting, mode=mode,
                        adminspace=adminspace)


def check_run_option(run: str, wildcard: bool = False) -> str:
    """``run`` if it is a valid ``--run`` value (``*`` allowed with ``wildcard``), else a
    ``ClaeError`` naming the flag."""
    try:
        return check_run(run, wildcard=wildcard)
    except ValueError as exc:
        raise ClaeError(f"--run: {exc}") from None


@dataclass
class TelemetryOptions:
    """What the telemetry flags of a command asked for."""

    enabled: bool = False
    run: str = "default"
    zenoh: ZenohOptions = field(default_factory=ZenohOptions)
    encoding: str = "json"
    rate_hz: float | None = None


def build_publisher(options: TelemetryOptions,
                    config: Mapping[str, Any] | None = None) -> TelemetryPublisher | None:
    """A publisher for ``options`` (``None`` with ``--no-telemetry``); ``ClaeError`` naming
    the flag on a bad run name, encoding, rate, zenoh config file or endpoint."""
    if not options.enabled:
        return None
    check_run_option(options.run)
    if options.encoding not in ENCODINGS:
        raise ClaeError(f"--telemetry-encoding {options.encoding!r}: use one of "
                        f"{', '.join(ENCODINGS)}")
    if options.rate_hz is not None and options.rate_hz <= 0:
        raise ClaeError(f"--telemetry-rate {options.rate_hz}: must be > 0")
    return TelemetryPublisher.open(options.zenoh, options.run, encoding=options.encoding,
                                   rate_hz=options.rate_hz, config=config)


_FLAGS = {
    "telemetry_enabled": (Annotated[bool, typer.Option(
        "--telemetry/--no-telemetry", help="Publish live telemetry over zenoh.",
        rich_help_panel=PANEL)], False),
    "telemetry_run": (Annotated[str, typer.Option(
        "--run", help="Run name: telemetry goes to clae/<run>/...", rich_help_panel=PANEL)],
        "default"),
    "zenoh_config": (ZenohConfigOption, None),
    "zenoh_connect": (ConnectOption, None),
    "zenoh_listen": (ListenOption, None),
    "zenoh_scouting": (ScoutingOption, True),
    "zenoh_mode": (ZenohModeOption, None),
    "telemetry_encoding": (Annotated[str, typer.Option(
        "--telemetry-encoding", help="Payload encoding: json or binary.",
        rich_help_panel=PANEL)], "json"),
    "telemetry_rate": (Annotated[float | None, typer.Option(
        "--telemetry-rate", help="Publish at most HZ steps per second of wall time (default: "
        "every step).",
        metavar="HZ", rich_help_panel=PANEL)], None),
}


def with_telemetry_options(command: Callable[..., Any]) -> Callable[..., Any]:
    """Decorate a typer command that takes ``telemetry: TelemetryOptions`` so it gets the
    flags ``--telemetry/--no-telemetry``, ``--run``, ``--zenoh-config``, ``--connect``,
    ``--listen``, ``--scouting/--no-scouting``, ``--zenoh-mode``, ``--telemetry-encoding``
    and ``--telemetry-rate`` instead."""
    signature = inspect.signature(command, eval_str=True)
    if "telemetry" not in signature.parameters:
        raise TypeError(f"{command.__name__} needs a 'telemetry: TelemetryOptions' parameter")
    kept = [p for name, p in signature.parameters.items() if name != "telemetry"]
    added = [inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=default,
                               annotation=annotation)
             for name, (annotation, default) in _FLAGS.items()]

    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        flags = {name: kwargs.pop(name, default) for name, (_, default) in _FLAGS.items()}
        telemetry = TelemetryOptions(
            enabled=flags["telemetry_enabled"], run=flags["telemetry_run"],
            zenoh=zenoh_options(flags["zenoh_config"], flags["zenoh_connect"],
                                flags["zenoh_listen"], flags["zenoh_scouting"],
                                mode=flags["zenoh_mode"]),
            encoding=flags["telemetry_encoding"], rate_hz=flags["telemetry_rate"])
        return command(*args, telemetry=telemetry, **kwargs)

    wrapper.__signature__ = signature.replace(parameters=_ordered(kept + added))  # type: ignore[attr-defined]
    wrapper.__annotations__ = {p.name: p.annotation for p in kept + added}
    del wrapper.__wrapped__  # typer must see the new signature, not the wrapped one
    return wrapper


def _ordered(parameters: list[inspect.Parameter]) -> list[inspect.Parameter]:
    """Keep positional parameters before keyword-only ones (a valid signature)."""
    return sorted(parameters, key=lambda p: p.kind == inspect.Parameter.KEYWORD_ONLY)
