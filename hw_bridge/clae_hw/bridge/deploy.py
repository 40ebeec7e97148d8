"""``clae hw deploy``: check every drone's weights against the bundle, then set the behavior
params, goals, groups, side and radii, upload obstacles and cameras, confirm everything,
and arm.

Nothing is written unless every drone passes the checks: its param TOC has every param the
bridge sets and the read-only ``clae.wHash``, whose value is the bundle's weights hash; the
swarm file's behavior is the one the bundle's steering policy was trained for. Every write
is confirmed by the drone's echo and read back afterwards; the lists are confirmed by the
counts the app logs (``uploads.py``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from clae_hw.bridge.bundle import BundleInfo
from clae_hw.bridge.commands import arm
from clae_hw.bridge.errors import BridgeError, DeployRefused
from clae_hw.bridge.link import Drone, SwarmLink
from clae_hw.bridge.logs import DroneLogs, plan_blocks, toc_sizes
from clae_hw.bridge.names import CONTROLLER, HIGH_LEVEL, OOT_CONTROLLER, WEIGHTS_HASH, AppNames
from clae_hw.bridge.params import same
from clae_hw.bridge.state import SwarmClock
from clae_hw.bridge.swarmfile import DroneSpec, SwarmSpec
from clae_hw.bridge.uploads import CONTROL_BLOCK, upload_world
from clae_hw.bridge.watchdog import DroneDeadline

#: firmware params set when the drone has them (recent firmware dropped enHighLevel: the
#: high-level commander is always on)
OPTIONAL = frozenset({HIGH_LEVEL})


@dataclass(frozen=True)
class LogRates:
    """Log rates: the state estimate and the app's variables (Hz)."""

    state_hz: float = 100.0
    slow_hz: float = 10.0


@dataclass
class DeployPlan:
    """What deploy sets on each drone, from a swarm spec, its bundle and the app's names."""

    spec: SwarmSpec
    bundle: BundleInfo
    names: AppNames

    def __post_init__(self) -> None:
        where = self.spec.path or "the command line"
        if self.bundle.behavior is None:
            if self.spec.steer:
                raise DeployRefused(f"{where}: bundle {self.bundle.path} has no steering "
                                    "policy (a base policy only); set steer = false")
        elif self.bundle.behavior != self.spec.behavior:
            raise DeployRefused(f"{where}: behavior {self.spec.behavior!r}, but bundle "
                                f"{self.bundle.path}'s steering policy was trained for "
                                f"{self.bundle.behavior!r}")
        if self.spec.behavior not in self.names.behaviors:
            raise DeployRefused(f"{self.names.source}: no behavior id for "
                                f"{self.spec.behavior!r}")

    def writes(self, drone: DroneSpec) -> list[tuple[str, float]]:
        """``(param, value)`` in write order: CLAE off first, then the rest."""
        n, s = self.names, self.spec
        out: list[tuple[str, float]] = [
            (n.param("enable"), 0), (CONTROLLER, OOT_CONTROLLER), (HIGH_LEVEL, 1),
            (n.param("behavior"), n.behaviors[s.behavior]), (n.param("steer"), int(s.steer)),
            (n.param("target_source"), 0)]
        out += list(zip(n.vector("goal"), drone.goal, strict=True))
        out += list(zip(n.vector("vref"), drone.vref, strict=True))
        out += [(n.param("group"), drone.group), (n.param("side"), s.side),
                (n.param("obstacle_radius"), s.obstacle_radius),
                (n.param("camera_radius"), s.camera_radius)]
        return out

    def drone_spec(self, drone: Drone) -> DroneSpec:
        """The swarm-file entry of a connected drone."""
        return self.spec.drones[drone.index]


@dataclass
class DroneReport:
    """What deploy did on one drone."""

    label: str
    weights_hash: int
    written: dict[str, float] = field(default_factory=dict)
    upload_rounds: int = 0
    param_resends: int = 0
    armed: bool | None = None   # None: not asked; False: sent, firmware cannot confirm


def ensure_logs(link: SwarmLink, names: AppNames, bundle: BundleInfo | None,
                rates: LogRates, timeout: float = 5.0) -> None:
    """Start the bridge's log blocks on every drone that has none yet."""
    gains, offsets = bundle.edit_layout(len(names.edit_params)) if bundle else ([], [])
    n_params = max([*gains, *offsets], default=-1) + 1

    def start(drone: Drone) -> None:
        if drone.logs is not None:
            return
        blocks = plan_blocks(names, toc_sizes(drone.cf), edit_params=n_params,
                             latents=min(len(bundle.latents) if bundle else 0,
                                         len(names.latents)),
                             state_hz=rates.state_hz, slow_hz=rates.slow_hz)
        logs = DroneLogs(drone.cf, blocks, drone.state, drone.label)
        drone.logs = logs
        logs.start(timeout=timeout - 0.5)

    link.require(link.each(start, timeout, "start log blocks"), "starting the log blocks")


def check_drones(link: SwarmLink, plan: DeployPlan, timeout: float = 10.0) -> dict[Drone, int]:
    """Every drone has the params deploy sets and runs the bundle's weights; its
    ``clae.wHash``. ``DeployRefused`` listing every drone that does not."""
    expected = plan.bundle.weights_hash

    def check(drone: Drone) -> int:
        assert drone.params is not None
        missing = [name for name, _ in plan.writes(plan.drone_spec(drone))
                   if name not in OPTIONAL and not drone.params.has(name)]
        if not drone.params.has(WEIGHTS_HASH):
            raise DeployRefused(
                f"the firmware has no param {WEIGHTS_HASH}: it cannot say which weights it "
                f"runs, so the bridge refuses it (flash a CLAE build that exposes "
                f"{WEIGHTS_HASH}, the first 4 bytes of its CLAE_MODEL_SOURCE_SHA256)")
        if missing:
            raise DeployRefused(f"the firmware has no param(s) {', '.join(missing)}")
        value = int(drone.params.read(WEIGHTS_HASH))
        if value != expected:
            raise DeployRefused(
                f"runs weights 0x{value:08x}, the bundle {plan.bundle.path} is "
                f"0x{expected:08x} (sha256 {plan.bundle.sha256[:16]}...): export it "
                "(clae export firmware), rebuild and flash (clae hw flash), or pick the "
                "bundle it was built from")
        return value

    outcomes = link.each(check, timeout, "check weights")
    failed = {d: o.error for d, o in outcomes.items() if not o.ok}
    if failed:
        listed = "; ".join(f"{d.label}: {e}" for d, e in failed.items())
        raise DeployRefused(f"deploy refused, nothing was written: {listed}")
    return {d: int(o.value) for d, o in outcomes.items()}  # type: ignore[arg-type]


def deploy(link: SwarmLink, plan: DeployPlan, *, rates: LogRates = LogRates(),
           do_arm: bool = True, timeout: float = 30.0,
           log: Callable[[str], None] = print) -> dict[Drone, DroneReport]:
    """Check, configure, confirm and arm every drone of an open ``link``."""
    hashes = check_drones(link, plan)
    ensure_logs(link, plan.names, plan.bundle, rates)
    names = plan.names

    def configure(drone: Drone) -> DroneReport:
        assert drone.params is not None
        spec = plan.drone_spec(drone)
        report = DroneReport(drone.label, hashes[drone])
        writes = [(n, v) for n, v in plan.writes(spec) if n not in OPTIONAL or
                  drone.params.has(n)]
        for name, value in writes:
            report.written[name] = drone.params.write(name, value)
        report.upload_rounds = upload_world(
            drone.cf, drone.state, drone.label, plan.spec.obstacles, plan.spec.cameras,
            (names.obstacles, names.cameras))
        differ = [(name, value, got) for name, value in writes
                  if not _equal(drone, name, got := drone.params.read(name), value)]
        if differ:
            listed = ", ".join(f"{n} = {g!r} (wrote {v!r})" for n, v, g in differ)
            raise BridgeError(f"read back differs: {listed}")
        if do_arm:
            report.armed = arm(drone.cf, drone.label)
        report.param_resends = drone.params.resends
        return report

    reports = link.require(link.each(configure, timeout, "configure"), "deploy")
    for drone, report in reports.items():
        armed = {None: "not armed", True: "armed", False: "arming sent (unconfirmed: old "
                 "firmware)"}[report.armed]
        log(f"{drone.label}: weights 0x{report.weights_hash:08x} ok, {len(report.written)} "
            f"params confirmed, {len(plan.spec.obstacles)} obstacles / "
            f"{len(plan.spec.cameras)} cameras confirmed, {armed}")
    return reports


def verify(link: SwarmLink, plan: DeployPlan, timeout: float = 20.0) -> None:
    """Without writing anything: the weights hash, every param and the uploaded counts are
    what deploy would set (``DeployRefused`` naming the differences: run deploy)."""
    check_drones(link, plan)
    names = plan.names

    def compare(drone: Drone) -> None:
        assert drone.params is not None
        differ = []
        for name, value in plan.writes(plan.drone_spec(drone)):
            if name in OPTIONAL and not drone.params.has(name):
                continue
            got = drone.params.read(name)
            if not _equal(drone, name, got, value):
                differ.append(f"{name} = {got!r} (the swarm file wants {value!r})")
        if drone.logs is not None:
            # the control block runs at the slow rate; 1.5 s of the drone's time
            deadline = DroneDeadline(SwarmClock([drone.state]), 1.5, backstop_rate=0.25)
            while not drone.state.view().packets.get(CONTROL_BLOCK) and not deadline.passed():
                time.sleep(0.02)
            values = drone.state.view().values
            counts = (values.get(names.obstacles), values.get(names.cameras))
            wanted = (len(plan.spec.obstacles), len(plan.spec.cameras))
            if None not in counts and counts != wanted:
                differ.append(f"{counts[0]:g} obstacles / {counts[1]:g} cameras uploaded "
                              f"(the swarm file has {wanted[0]} / {wanted[1]})")
        if differ:
            raise DeployRefused("; ".join(differ))

    outcomes = link.each(compare, timeout, "verify")
    failed = {d: o.error for d, o in outcomes.items() if not o.ok}
    if failed:
        listed = "; ".join(f"{d.label}: {e}" for d, e in failed.items())
        raise DeployRefused(f"not deployed as the swarm file says (run clae hw deploy, or "
                            f"fly --deploy): {listed}")


def _equal(drone: Drone, name: str, got: float | int, value: float) -> bool:
    element = drone.cf.param.toc.get_element_by_complete_name(name)
    wanted: float | int = float(value) if element.pytype in ("<f", "<d", "<e") else int(value)
    return same(element.pytype, got, wanted)
