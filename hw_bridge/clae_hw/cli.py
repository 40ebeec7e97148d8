"""``clae hw``: the hardware bridge's commands.

``sim`` runs software Crazyflies; ``scan``, ``deploy``, ``fly``, ``stop`` and ``flash`` are
the ground station for a swarm of real ones (radio URIs) or software ones (UDP URIs).
Drones come from the command line (URIs) or a swarm file (``--swarm``; see
hw_bridge/README.md).
"""

from __future__ import annotations

import signal
import threading
import time
from pathlib import Path
from typing import Annotated, Any

import typer

from clae_hw.bridge.safety import LINK_TIMEOUT
from clae_sdk.telemetry import TelemetryOptions, build_publisher, with_telemetry_options

hw_app = typer.Typer(help="Crazyflie hardware bridge: software Crazyflies and the ground "
                          "station for real ones.", no_args_is_help=True)

UrisArg = Annotated[list[str] | None, typer.Argument(
    help="Crazyflie URIs (radio://0/80/2M/E7E7E7E7E7, udp://127.0.0.1:19850); or --swarm.",
    show_default=False)]
SwarmOpt = Annotated[Path | None, typer.Option(
    "--swarm", help="Swarm file (TOML): drones, goals, groups, world, bundle.")]
BundleOpt = Annotated[Path | None, typer.Option(
    help="Bundle directory (with URIs; a swarm file names its own).")]
BehaviorOpt = Annotated[str | None, typer.Option(
    help="velocity | formation | stealth (with URIs; default: the bundle's).")]
GoalOpt = Annotated[list[str] | None, typer.Option(
    "--goal", help="X,Y,Z goal of each URI in order (with URIs; once per URI).")]
CacheOpt = Annotated[Path | None, typer.Option(
    help="cflib TOC cache directory (default $CLAE_HW_CACHE or ~/.cache/clae/cflib-toc).")]
ConnectTimeoutOpt = Annotated[float, typer.Option(
    min=0.5, help="Seconds to wait for each connection attempt (2 attempts).")]


@hw_app.callback()
def _hw() -> None:
    """Crazyflie hardware bridge: software Crazyflies and the ground station for real ones."""


# ---------------------------------------------------------------------------- helpers
def _goal(text: str) -> tuple[float, float, float]:
    from clae_hw.bridge.errors import BridgeError

    try:
        x, y, z = (float(v) for v in text.split(","))
    except ValueError:
        raise BridgeError(f"--goal {text!r}: expected X,Y,Z (metres, e.g. 1.5,0,1)") from None
    return x, y, z


def _spec(uris: list[str] | None, swarm: Path | None, bundle: Path | None,
          behavior: str | None, goals: list[str] | None) -> Any:
    """The swarm spec of the command line: a swarm file, or URIs with --bundle/--goal."""
    from clae_hw.bridge.bundle import load_bundle_info
    from clae_hw.bridge.errors import BridgeError
    from clae_hw.bridge.swarmfile import (
        BEHAVIORS,
        URI,
        DroneSpec,
        SwarmSpec,
        check_behavior,
        load_swarm,
    )

    if swarm is not None:
        if uris or bundle or behavior or goals:
            raise BridgeError("--swarm names the drones, bundle and goals: give either URIs "
                              "(with --bundle and --goal) or --swarm")
        return load_swarm(swarm)
    if not uris:
        raise BridgeError("no drones: give URIs or --swarm FILE")
    if bundle is None:
        raise BridgeError("--bundle DIR is needed with URIs (a swarm file names its own)")
    for uri in uris:
        if not URI.match(uri):
            raise BridgeError(f"{uri!r} is not a cflib URI (radio://0/80/2M/E7E7E7E7E7, "
                              "udp://127.0.0.1:19850)")
    goals = goals or []
    if len(goals) != len(uris):
        raise BridgeError(f"--goal: {len(goals)} given for {len(uris)} URI(s); give one "
                          "X,Y,Z per URI, in order (or use --swarm)")
    info = load_bundle_info(bundle)
    behavior = behavior or info.behavior or "velocity"
    if behavior not in BEHAVIORS:
        raise BridgeError(f"--behavior {behavior!r}: use one of {', '.join(BEHAVIORS)}")
    spec = SwarmSpec(behavior=behavior, bundle=bundle.resolve(),
                     drones=tuple(DroneSpec(i, uri, _goal(g))
                                  for i, (uri, g) in enumerate(zip(uris, goals, strict=True))),
                     steer=info.behavior is not None)
    check_behavior(spec, "the command line")
    return spec


# ---------------------------------------------------------------------------- sim
FORMATION_BUNDLE = Path(__file__).resolve().parents[2] / "clae_sdk" / "artifacts" / \
    "formation" / "clae"


@hw_app.command("sim")
def sim(
    drones: int = typer.Option(8, "--drones", "-n", min=1, help="How many Crazyflies."),
    base_port: int = typer.Option(19850, help="UDP port of drone 0; drone i is on base + i."),
    host: str = typer.Option("127.0.0.1", help="Address to serve on."),
    loss: float = typer.Option(0.0, min=0.0, max=1.0,
                               help="Drop each packet, both ways, with this probability."),
    latency_ms: float = typer.Option(0.0, min=0.0, help="Delay every outgoing packet (ms)."),
    seed: int = typer.Option(0, help="Seed of the world's episode (and of the loss draws: "
                                     "drone i uses seed + i)."),
    seconds: float = typer.Option(0.0, min=0.0, help="Stop after this long (0: until Ctrl-C)."),
    bundle: Path | None = typer.Option(None, help="The bundle the drones' firmware is built "
                                                  "from (its C core flies them; clae.wHash "
                                                  "is its hash). Default: the shipped "
                                                  "formation CLAE bundle."),
    scenario: str = typer.Option("random_to_square", help="The SDK scenario whose episode "
                                                          "the world is (starts, goals, "
                                                          "groups, obstacles, cameras)."),
    swarm_file: Path = typer.Option(Path("sim_swarm.toml"), help="Where to write the swarm "
                                                                 "file of the episode, for "
                                                                 "clae hw deploy / fly."),
    record: Path | None = typer.Option(None, help="Write the world's ticks here (.npz) at "
                                                  "the end (clae_hw.sitl.replay compares "
                                                  "them with the SDK's simulation)."),
    hover: bool = typer.Option(False, "--hover", help="No world: drones that only move as "
                                                      "high-level commands say (protocol "
                                                      "tests; --spacing places them)."),
    spacing: float = typer.Option(0.5, help="--hover: start x of drone i is spacing * i (m)."),
    weights_hash: str | None = typer.Option(None, help="--hover: serve this clae.wHash (hex, "
                                                       "e.g. 0xf543e12e)."),
) -> None:
    """Run N software Crazyflies that cflib reaches at udp://HOST:BASE+i, flying one SDK
    simulator episode with the firmware's C core (or, with --hover, without physics)."""
    import errno
    import socket

    from clae_hw.appsource import load_tocs
    from clae_hw.bridge.bundle import load_bundle_info
    from clae_hw.bridge.errors import BridgeError
    from clae_hw.sitl import ClaeAppModel, with_weights_hash
    from clae_hw.sitl.swarm import SoftSwarm

    def cannot_serve(port: int, exc: Exception) -> BridgeError:
        if isinstance(exc, OSError) and exc.errno == errno.EADDRINUSE:
            return BridgeError(
                f"UDP port {port} on {host} is in use (drone {port - base_port} of "
                f"{drones}): give another --base-port (drone i serves on base + i), or stop "
                f"the process using it (another clae hw sim? ss -ulpn 'sport = :{port}' "
                "names it)")
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        return BridgeError(f"cannot serve a software Crazyflie on udp://{host}:{port}: {why} "
                           "(check --host and --base-port)")

    for port in range(base_port, base_port + drones):  # before building anything
        probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            probe.bind((host, port))
        except (OSError, OverflowError) as exc:
            raise cannot_serve(port, exc) from None
        finally:
            probe.close()

    tocs = load_tocs()
    world = None
    if hover:
        served = None
        if bundle is not None or weights_hash is not None:
            served = load_bundle_info(bundle).weights_hash if bundle is not None else \
                int(weights_hash, 16)  # type: ignore[arg-type]
            tocs = with_weights_hash(tocs, served)

        def make_model(i: int, tocs: Any) -> Any:
            return ClaeAppModel(params=tocs.params.defaults(), start=(spacing * i, 0.0, 0.0))
    else:
        from clae_hw.sitl.world import SimWorld

        bundle = bundle or FORMATION_BUNDLE
        info = load_bundle_info(bundle)
        served = info.weights_hash
        tocs = with_weights_hash(tocs, served)
        typer.echo(f"building the C core of {bundle} ...")
        world = SimWorld(bundle, scenario, seed, drones, tocs.params.defaults(),
                         core_cache=Path.home() / ".cache" / "clae" / "hw-sim",
                         record=record is not None)

        def make_model(i: int, tocs: Any) -> Any:
            return world.drones[i]

    try:
        soft_swarm = SoftSwarm(drones, base_port, host, loss=loss, latency_ms=latency_ms,
                               seed=seed, spacing=spacing, tocs=tocs, make_model=make_model)
    except OSError as exc:  # taken since the check above
        if world is not None:
            world.close()
        cause = exc.__cause__ if isinstance(exc.__cause__, OSError) else exc
        taken = next((p for p in range(base_port, base_port + drones)
                      if f":{p}:" in str(exc)), base_port)
        raise cannot_serve(taken, cause) from None
    with soft_swarm as swarm:
        for line in swarm.tocs.warnings:
            typer.echo(f"warning: {line}", err=True)
        if served is not None:
            hash_note = f"; clae.wHash 0x{served:08x}"
        elif "clae.wHash" in swarm.tocs.params:
            default = int(swarm.tocs.params.defaults()["clae.wHash"])
            hash_note = f"; clae.wHash 0x{default:08x} (no --bundle: deploy refuses)"
        else:
            hash_note = "; no clae.wHash (deploy refuses)"
        typer.echo(f"{len(swarm)} software Crazyflie(s), {len(swarm.tocs.params)} params, "
                   f"{len(swarm.tocs.logs)} log variables; loss {loss:g}, latency "
                   f"{latency_ms:g} ms{hash_note}")
        if world is not None:
            from clae_hw.sitl.world import swarm_file_text

            swarm_file.write_text(swarm_file_text(world, swarm.uris, info.behavior or "velocity"))
            typer.echo(f"world: scenario {scenario}, seed {seed}, the C core of {bundle}; "
                       f"swarm file {swarm_file} (clae hw fly --swarm {swarm_file} --deploy)")
            world.start()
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
        if world is not None:
            world.close()
            if record is not None:
                world.record().save(record)
                typer.echo(f"recorded {world.tick} ticks to {record}")
            if world.lag_ms > 0:
                typer.echo(f"the world's clock ended {world.lag_ms / 1000:.2f} s behind wall "
                           f"time (a loaded machine: the drones' clocks, sitl.lagMs, show it)")
        cpu = swarm.reactor.cpu_seconds
        typer.echo(f"stopped; log packets sent: {sum(s.stats['log_data'] for s in swarm)}, "
                   f"reactor CPU {cpu:.2f} s")


# ---------------------------------------------------------------------------- scan
@hw_app.command("scan")
def scan_cmd(
    address: Annotated[str | None, typer.Option(
        help="Host the UDP driver probes on ports 19850-19859 (cflib's SCAN_ADDRESS).")] = None,
    radio_address: Annotated[str | None, typer.Option(
        help="Radio address to scan for, hex (default E7E7E7E7E7).")] = None,
) -> None:
    """List the Crazyflies cflib finds (Crazyradio, USB, UDP), one URI a line."""
    from clae_hw.bridge.errors import BridgeError
    from clae_hw.bridge.scan import scan

    radio = None
    if radio_address is not None:
        try:
            radio = int(radio_address, 16)
        except ValueError:
            raise BridgeError(f"--radio-address {radio_address!r}: expected hex, e.g. "
                              "E7E7E7E7E7") from None
    found = scan(address, radio)
    for uri in found:
        typer.echo(uri)
    typer.echo(f"{len(found)} Crazyflie(s) found", err=True)


# ---------------------------------------------------------------------------- deploy
@hw_app.command("deploy")
def deploy_cmd(
    uris: UrisArg = None, swarm: SwarmOpt = None, bundle: BundleOpt = None,
    behavior: BehaviorOpt = None, goal: GoalOpt = None, cache: CacheOpt = None,
    connect_timeout: ConnectTimeoutOpt = 10.0,
    arm: Annotated[bool, typer.Option("--arm/--no-arm", help="Arm at the end.")] = True,
) -> None:
    """Check each drone's weights hash (clae.wHash) against the bundle, set the behavior
    params, goals, groups, side, obstacles and cameras, confirm every write, arm."""
    from clae_hw.bridge.bundle import load_bundle_info
    from clae_hw.bridge.deploy import DeployPlan, deploy
    from clae_hw.bridge.link import SwarmLink
    from clae_hw.bridge.names import load_names

    spec = _spec(uris, swarm, bundle, behavior, goal)
    plan = DeployPlan(spec, load_bundle_info(spec.bundle), load_names())
    typer.echo(f"bundle {spec.bundle}: weights 0x{plan.bundle.weights_hash:08x}, behavior "
               f"{plan.bundle.behavior}, {len(spec.drones)} drone(s)")
    with SwarmLink(spec.uris, cache, connect_timeout=connect_timeout, log=typer.echo) as link:
        deploy(link, plan, do_arm=arm, log=typer.echo)
    typer.echo(f"deployed {len(spec.drones)} drone(s)")


# ---------------------------------------------------------------------------- fly
@hw_app.command("fly")
@with_telemetry_options
def fly_cmd(
    uris: UrisArg = None, swarm: SwarmOpt = None, bundle: BundleOpt = None,
    behavior: BehaviorOpt = None, goal: GoalOpt = None, cache: CacheOpt = None,
    connect_timeout: ConnectTimeoutOpt = 10.0,
    seconds: Annotated[float, typer.Option(min=0.0, help="Seconds CLAE flies.")] = 10.0,
    height: Annotated[float | None, typer.Option(help="Take-off height (m).")] = None,
    takeoff_seconds: Annotated[float | None, typer.Option(help="Take-off time (s).")] = None,
    land_seconds: Annotated[float | None, typer.Option(help="Landing time (s).")] = None,
    on_link_loss: Annotated[str, typer.Option(
        help="When one drone's link is lost: hold (the others fly on) or land (all).")] = "hold",
    link_timeout: Annotated[float, typer.Option(
        min=0.05, help="Seconds without fresh data (or with a stopped drone clock) that "
                       "count as a lost link.")] = LINK_TIMEOUT,
    do_deploy: Annotated[bool, typer.Option(
        "--deploy/--no-deploy", help="Deploy first (default: only verify that the drones "
                                     "are deployed as the swarm file says).")] = False,
    state_rate: Annotated[float, typer.Option(help="State-estimate log rate (Hz).")] = 100.0,
    slow_rate: Annotated[float, typer.Option(
        help="Rate of the app's logs: forces, edit params, latents (Hz).")] = 10.0,
    *, telemetry: TelemetryOptions,
) -> None:
    """Take off (high-level commander), set clae.enable = 1, fly SECONDS under the safety
    policy, land. Ctrl-C lands everything; a second Ctrl-C stops every motor."""
    from dataclasses import replace

    from clae_hw.bridge.bundle import load_bundle_info
    from clae_hw.bridge.deploy import DeployPlan, LogRates, deploy, ensure_logs, verify
    from clae_hw.bridge.flight import LAG_RATIO, Flight
    from clae_hw.bridge.link import SwarmLink
    from clae_hw.bridge.names import load_names
    from clae_hw.bridge.safety import SafetyPolicy
    from clae_hw.bridge.telemetry import TelemetryBridge

    policy = SafetyPolicy(max_age=link_timeout, stale_after=link_timeout,
                          on_link_loss=on_link_loss)
    spec = _spec(uris, swarm, bundle, behavior, goal)
    overrides = {k: v for k, v in (("height", height), ("takeoff_seconds", takeoff_seconds),
                                   ("land_seconds", land_seconds)) if v is not None}
    for key, value in overrides.items():
        if value <= 0:
            raise typer.BadParameter(f"--{key.replace('_', '-')} must be > 0")
    settings = replace(spec.flight, **overrides)
    info = load_bundle_info(spec.bundle)
    names = load_names()
    plan = DeployPlan(spec, info, names)
    rates = LogRates(state_rate, slow_rate)
    publisher = build_publisher(telemetry, config={
        "source": "clae hw fly", "behavior": spec.behavior, "bundle": str(spec.bundle),
        "weights_hash": f"0x{info.weights_hash:08x}", "uris": spec.uris})
    try:
        with SwarmLink(spec.uris, cache, connect_timeout=connect_timeout,
                       log=typer.echo) as link:
            if do_deploy:
                deploy(link, plan, rates=rates, log=typer.echo)
            else:
                ensure_logs(link, names, info, rates)
                verify(link, plan)
            ensure_logs(link, names, info, rates)
            bridge = None if publisher is None else TelemetryBridge(
                publisher, link.drones, spec, names, info)
            report = Flight(link, spec, names, policy=policy, settings=settings,
                            telemetry=bridge, log=typer.echo).run(seconds)
    finally:
        if publisher is not None:
            publisher.close()
    typer.echo(f"{report.outcome}: {report.seconds_flown:.1f} s flown, "
               f"{sum(report.landed.values())}/{len(report.landed)} reported down"
               + (f", {report.telemetry_steps} telemetry steps" if publisher else ""))
    if report.clock_ratio is not None and report.clock_ratio < LAG_RATIO:
        typer.echo(f"  the drones' clocks ran at {report.clock_ratio:.2f} of wall speed "
                   f"({len(report.clock_lags)} lag episode(s)): a slow software swarm")
    for index, why in sorted(report.excluded.items()):
        typer.echo(f"  cf{index} excluded: {why}")
    if report.outcome != "completed" or report.excluded or not all(report.landed.values()):
        raise typer.Exit(1)


# ---------------------------------------------------------------------------- stop
@hw_app.command("stop")
def stop_cmd(
    uris: UrisArg = None, swarm: SwarmOpt = None,
    cache: Annotated[Path | None, typer.Option(
        help="cflib TOC cache directory, for links other than udp:// and radio:// "
             "(default $CLAE_HW_CACHE or ~/.cache/clae/cflib-toc).")] = None,
) -> None:
    """Emergency stop for every drone at once: supervisor emergency stop, CLAE off,
    high-level stop, stop setpoint, disarm, repeated for at least 0.2 s (up to 1.2 s
    for a drone that does not answer). Motors go off: drones fall. One line per drone;
    exit code 1 naming every drone not reached (udp: no answer; radio: no ack)."""
    from clae_hw.estop import report, resolve_enable, stop, targets

    uris_to_stop = targets(uris, swarm)
    enable = resolve_enable(lambda line: typer.echo(line, err=True))
    lines, error = report(stop(uris_to_stop, enable,
                               cache=str(cache) if cache is not None else None))
    for line in lines:
        typer.echo(line)
    if error is not None:
        typer.echo(f"error: {error}", err=True)
        raise typer.Exit(1)


# ---------------------------------------------------------------------------- flash
@hw_app.command("flash")
def flash_cmd(
    image: Annotated[Path, typer.Argument(help="Firmware binary (cf2.bin) to write.")],
    uris: UrisArg = None, swarm: SwarmOpt = None,
    check: Annotated[bool, typer.Option("--check/--no-check",
                                        help="Check the STM32 vector table first.")] = True,
) -> None:
    """Flash IMAGE to each drone (radio URIs) with cflib's bootloader (warm boot)."""
    from clae_hw.bridge.flash import flash
    from clae_hw.estop import targets

    flash(image, targets(uris, swarm), check_vectors=check, log=typer.echo)
