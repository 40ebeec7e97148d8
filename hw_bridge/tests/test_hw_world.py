"""The software swarm with bodies: 8 software Crazyflies in one SDK simulator episode, each
flown by the firmware's C core (compiled for the host from the shipped formation bundle),
driven by the real bridge (``clae hw fly`` in a process of its own, real cflib over UDP).

* A steered formation episode flown through the bridge matches the SDK's own simulation of
  the same episode (its torch models, same starts, the same per-drone start ticks) within
  5 cm, and its telemetry arrives in zenoh.
* Killing the bridge process mid-flight (SIGKILL: no landing commands) leaves every drone
  landing on its own: the firmware's ground-link watchdog (no heartbeat for
  ``clae.linkTmo``).
* The watchdog's rules on a world without any link (hand-driven ticks).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from bridge_helpers import BRIDGE_PORTS, REPO
from clae_hw.appsource import load_tocs
from clae_hw.bridge.bundle import load_bundle_info
from clae_hw.bridge.heartbeat import HEARTBEAT
from clae_hw.commands import Takeoff
from clae_hw.sitl import SoftSwarm, with_weights_hash
from clae_hw.sitl.replay import compare
from clae_hw.sitl.supervisor import State
from clae_hw.sitl.world import SimWorld, WorldRecord, swarm_file_text
from hw_helpers import free_ports, wait_until

from clae_sdk.telemetry import TelemetrySubscriber, listening_endpoints, loopback_options

FORMATION = REPO / "clae_sdk" / "artifacts" / "formation" / "clae"
SCENARIO, SEED = "random_to_square", 0
CLAE = Path(sys.executable).with_name("clae")
TOLERANCE_M = 0.05


@pytest.fixture(scope="module")
def core_cache(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("core")


@pytest.fixture
def world(core_cache: Path, tmp_path: Path):
    """A started world of 8 drones served on free ports, its servers and its swarm file."""
    tocs = with_weights_hash(load_tocs(), load_bundle_info(FORMATION).weights_hash)
    sim = SimWorld(FORMATION, SCENARIO, SEED, 8, tocs.params.defaults(), core_cache=core_cache)
    swarm = SoftSwarm(8, free_ports(8, BRIDGE_PORTS), make_model=lambda i, _: sim.drones[i],
                      tocs=tocs, seed=7)
    path = tmp_path / "swarm.toml"
    path.write_text(swarm_file_text(sim, swarm.uris, "formation"))
    sim.start()
    yield sim, swarm, path
    sim.close()
    swarm.close()


def _fly(swarm_file: Path, seconds: float, tmp: Path, *extra: str) -> subprocess.Popen:
    """``clae hw fly`` in a process of its own; a 1 s landing (the bridge waits 2 s more for
    it, which leaves room for a world slowed down by a busy machine) and a 2 s link limit
    (in two full test runs, late in the run, the data of one or all drones stopped for
    0.5 s while this process served them, the cause not found; the 0.5 s link-loss policy
    itself is tested in test_hw_fly.py)."""
    return subprocess.Popen([str(CLAE), "hw", "fly", "--swarm", str(swarm_file), "--deploy",
                             "--seconds", str(seconds), "--cache", str(tmp / "toc"),
                             "--land-seconds", "1", "--link-timeout", "2", *extra],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})


def test_steered_formation_episode_matches_the_sdk_simulation(world, tmp_path: Path) -> None:
    """``clae hw fly`` (deploy, take-off, to the starts, 15 s of CLAE, landing) against the
    world, with 20 % of the packets lost both ways from the take-off on (cflib cannot
    download TOCs under loss): every link is kept and the episode completes; the flown
    positions over the steered window stay within 5 cm of the SDK's torch simulation of
    the same episode (each drone from the tick its clae.enable arrived); state telemetry
    of all 8 drones reaches zenoh; the supervisor's commander watchdog never fired."""
    sim, swarm, swarm_file = world
    session = loopback_options(listen=["tcp/127.0.0.1:0"]).open()
    subscriber = TelemetrySubscriber(session, "hwworld")
    try:
        endpoint = listening_endpoints(session)[0]
        bridge = _fly(swarm_file, 15.0, tmp_path, "--telemetry", "--run", "hwworld",
                      "--connect", endpoint, "--no-scouting")
        took_off = wait_until(lambda: all(any(isinstance(c, Takeoff) for c in d.commands)
                                          for d in sim.drones), 90.0)
        for server in swarm:
            server.faults.set_loss(0.2)
        output, _ = bridge.communicate(timeout=240)  # a slow world stretches the flight
        messages = list(subscriber.messages(timeout=1.0))
    finally:
        subscriber.close()
        session.close()
    assert took_off and bridge.returncode == 0, output
    assert "completed: 15.0 s flown, 8/8 reported down" in output, output
    dropped = sum(server.faults.dropped_in + server.faults.dropped_out for server in swarm)
    assert dropped > 1000  # the loss was there
    sim.close()  # the world's thread would share the CPU with the comparison
    result = compare(sim.record(), FORMATION, SCENARIO, SEED)
    start, end = result.window
    skew = result.starts.max() - result.starts.min()
    moved = np.linalg.norm(result.flown[-1] - result.flown[0], axis=-1)
    print(f"\nsteered window {end - start} ticks, start skew {skew} ticks, drones moved "
          f"{moved.min():.2f}-{moved.max():.2f} m; max deviation from the SDK "
          f"{result.deviation.max():.3g} m (final {result.deviation[-1].max():.3g} m); "
          f"{dropped} packets dropped")
    # every drone steered for >= 6 s of world time (15 s of flight; a busy machine slows the
    # world down, to 910 ticks once in a full test run)
    assert end - start >= 600 and (result.starts >= 0).all()
    assert moved.min() > 0.3
    assert result.deviation.max() < TOLERANCE_M
    states = [m for m in messages if m.kind == "state"]
    assert {m.robot for m in states} == set(range(8))
    assert len(states) >= 8 * 100
    assert "excluded" not in output
    # under the firmware's supervisor: the commander stayed fed all flight (the high-level
    # planner holds the starts while the app flies in force mode), nobody was cut or locked
    for drone in sim.drones:
        assert drone.supervisor.max_age_in_flight_ms < 500, drone.index
        assert drone.supervisor.state not in (State.EXCEPT_FREE_FALL, State.LOCKED,
                                              State.CRASHED), drone.index


def test_killed_bridge_leaves_every_drone_landing_on_its_own(world, tmp_path: Path) -> None:
    """SIGKILL the bridge while CLAE flies all 8 drones: each starts landing by itself
    (reason: the ground link) within clae.linkTmo + 0.2 s of world time, and all are down."""
    sim, _, swarm_file = world
    for drone in sim.drones:  # the firmware param, as an operator may set it: land faster
        drone.set_param("clae.landVz", 1.0)
    bridge = _fly(swarm_file, 60.0, tmp_path)
    try:
        flying = wait_until(lambda: all(d.mode == "flying" for d in sim.drones), 60.0)
        assert flying, [d.mode for d in sim.drones]
        time.sleep(0.5)
        bridge.send_signal(signal.SIGKILL)
        killed = sim.seconds()
        bridge.wait(10)
    finally:
        if bridge.poll() is None:
            bridge.kill()
    timeout = sim.drones[0].params["clae.linkTmo"] / 1000.0
    assert wait_until(lambda: all(d.mode in ("landing", "landed") for d in sim.drones),
                      timeout + 20.0), [d.mode for d in sim.drones]  # wall s: a slow world
    delays = [d.landing_since - killed for d in sim.drones]
    print(f"\nlanding began {min(delays):.2f}-{max(delays):.2f} s (world time) after the kill; "
          f"clae.linkTmo {timeout:g} s")
    assert all(d.landing_reason == "link" for d in sim.drones)
    assert all(0.0 < delay <= timeout + 0.2 for delay in delays)
    assert wait_until(lambda: all(d.mode == "landed" for d in sim.drones), 30.0)
    assert all(d.state()["z"] == 0.0 for d in sim.drones)


def _ticks(world: SimWorld, n: int) -> None:
    for _ in range(n):
        world.step()


def test_ground_link_watchdog_rules(core_cache: Path) -> None:
    """No heartbeat ever: nothing happens. Heartbeats, then silence for clae.linkTmo: an
    airborne drone with clae.enable = 0 lands, one on the floor does not; heartbeats back
    end that landing (the commander flies again). With clae.enable = 1 the watchdog lands
    the core's flight, which stays landed until clae.enable = 0 and the link is back.
    clae.linkTmo = 0: off."""
    tocs = load_tocs()
    sim = SimWorld(FORMATION, SCENARIO, SEED, 8, tocs.params.defaults(), core_cache=core_cache,
                   record=False)
    air, ground, off = sim.drones[0], sim.drones[1], sim.drones[2]
    off.set_param("clae.linkTmo", 0)
    heading = air.state()["yaw"]
    for drone in (air, off):
        drone.on_command(Takeoff(1.0, 0.5, 0.0, True))
    _ticks(sim, 150)  # no heartbeat yet: the watchdog is not armed
    assert air.state()["z"] == pytest.approx(1.0) and air.mode == "off"
    assert air.state()["yaw"] == pytest.approx(heading, abs=1e-4)  # take-off kept it
    for drone in (air, ground, off):
        drone.on_appchannel(bytes([HEARTBEAT]))
    _ticks(sim, 100)  # exactly clae.linkTmo (1000 ms) without one: not yet
    assert air.mode == "off"
    _ticks(sim, 2)
    assert air.mode == "landing" and air.landing_reason == "link"
    assert ground.mode == "off" and off.mode == "off"
    _ticks(sim, 100)
    assert air.state()["z"] < 1.0 - 0.25
    air.on_appchannel(bytes([HEARTBEAT]))
    _ticks(sim, 1)
    assert air.mode == "off"  # the commander again, holding where the landing left it
    held = air.state()["z"]
    _ticks(sim, 20)
    assert air.state()["z"] == pytest.approx(held)
    air.set_param("clae.enable", 1)
    for _ in range(100):  # the core flies it while heartbeats come
        air.on_appchannel(bytes([HEARTBEAT]))
        _ticks(sim, 1)
    assert air.mode == "flying"
    _ticks(sim, 102)
    assert air.mode == "landing" and air.landing_reason == "link"
    air.on_appchannel(bytes([HEARTBEAT]))
    _ticks(sim, 500)
    assert air.mode == "landed" and air.state()["z"] == 0.0  # heartbeats do not undo it
    air.set_param("clae.enable", 0)
    _ticks(sim, 1)
    assert air.mode == "landed"  # the link is still lost: it stays down
    air.on_appchannel(bytes([HEARTBEAT]))
    _ticks(sim, 1)
    assert air.mode == "off"


def test_hw_sim_serves_the_world_and_writes_its_swarm_file(tmp_path: Path,
                                                          core_cache: Path) -> None:
    """``clae hw sim --drones 8`` (the defaults: the shipped formation bundle in
    random_to_square): a swarm file the bridge accepts (8 drones in two groups of 4, the
    episode's airborne starts and goals, its obstacles, the bundle), and --record's ticks."""
    import clae_hw
    import typer
    from clae_hw.bridge.swarmfile import load_swarm
    from typer.testing import CliRunner

    app = typer.Typer()

    @app.callback()
    def _root() -> None:
        """root"""

    clae_hw.clae_register_commands(app=app)
    base = free_ports(8, BRIDGE_PORTS)
    swarm_file, record = tmp_path / "sim_swarm.toml", tmp_path / "world.npz"
    result = CliRunner().invoke(app, ["hw", "sim", "--drones", "8", "--base-port", str(base),
                                      "--seconds", "2", "--swarm-file", str(swarm_file),
                                      "--record", str(record)])
    assert result.exit_code == 0, result.output
    assert f"udp://127.0.0.1:{base + 7}" in result.output
    spec = load_swarm(swarm_file)
    assert spec.behavior == "formation" and spec.bundle == FORMATION.resolve()
    assert spec.uris == [f"udp://127.0.0.1:{base + i}" for i in range(8)]
    assert sorted(d.group for d in spec.drones) == [0] * 4 + [1] * 4
    world = SimWorld(FORMATION, SCENARIO, SEED, 8, load_tocs().params.defaults(),
                     core_cache=core_cache, record=False)
    state = world.sim.state
    assert [d.start for d in spec.drones] == [tuple(p) for p in state.starts[0].tolist()]
    assert [d.goal for d in spec.drones] == [tuple(p) for p in state.goals[0].tolist()]
    assert list(spec.obstacles) == [tuple(p) for p in state.obstacles[0].tolist()]
    assert all(d.start[2] > 0 for d in spec.drones)
    ticks = len(WorldRecord.load(record).pos)
    assert f"recorded {ticks} ticks" in result.output
    # 2 s of wall time: about 200 ticks on an idle machine, never more (the world never
    # races), fewer on a loaded one (72 beside two CPU hogs on 2 cores: its clock falls
    # behind and sitl.lagMs says by how much, test_hw_realtime.py)
    assert 10 <= ticks <= 260, ticks


def test_a_drone_logs_the_edit_params_as_the_app_does(core_cache: Path) -> None:
    """The shipped formation bundle edits 32 latents (affine, 64 params): claeEdit.p0..p15
    are the first 16 latents' gains, p16..p31 their offsets (clae_app_main.c)."""
    world = SimWorld(FORMATION, SCENARIO, SEED, 8, load_tocs().params.defaults(),
                     core_cache=core_cache, record=False)
    drone = world.drones[0]
    drone._out = {"params": [float(i) for i in range(64)], "selected": [0.0] * 32,
                  "actions": [0.0] * 4}
    logged = [drone.log_value(f"claeEdit.p{i}") for i in range(32)]
    assert logged == [float(i) for i in range(16)] + [float(32 + i) for i in range(16)]
    assert drone.log_value("claeEdit.p40") == 0.0  # past the app's 32
