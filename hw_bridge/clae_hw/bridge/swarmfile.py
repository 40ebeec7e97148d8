"""The swarm file: which Crazyflies fly, where to, in which world, with which bundle.

TOML, one file per flight setup (see hw_bridge/README.md for the reference)::

    behavior = "velocity"                  # velocity | formation | stealth
    bundle = "clae_sdk/artifacts/velocity/clae"   # relative to this file, else to the cwd
    side = 0.5                             # formation square side (m)
    steer = true                           # false: the unedited base policy flies

    [[drones]]
    uri = "radio://0/80/2M/E7E7E7E701"
    goal = [2.0, 1.0, 1.0]                 # m, world
    group = 0                              # formation group (0..255)
    start = [0.0, 0.0, 1.0]                # optional: where the steered episode starts
    vref = [0.0, 0.0, 0.0]                 # optional: velocity behavior's v* (m/s)

    [obstacles]                            # optional: a-priori cylinders
    radius = 0.3
    xy = [[1.0, 0.5], [-1.0, 2.0]]

    [cameras]                              # optional: surveillance cameras
    radius = 2.5
    rows = [[0.0, 3.0, 0.0, -1.0]]         # x, y, facing x, facing y (unit vector)

    [flight]                               # optional: defaults shown
    height = 1.0
    takeoff_seconds = 2.0
    land_seconds = 3.0
    start_tolerance = 0.3
    position_seconds = 2.0

A drone's ``start``: before take-off the drone must stand within ``start_tolerance`` (xy)
of it; a start above the floor (z > 0) is flown to after take-off (``go_to`` in
``position_seconds``), so steering begins there.

Every error names the file, the field and what is accepted.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from clae_hw.bridge.errors import BridgeError

BEHAVIORS = ("velocity", "formation", "stealth")
URI = re.compile(r"^(radio|udp|usb|tcp|serial|prrt)://\S+$")
FORMATION_GROUP_SIZE = 4  # the formation head needs 3 teammates per robot
TOP_KEYS = ("behavior", "bundle", "side", "steer", "drones", "obstacles", "cameras", "flight")
DRONE_KEYS = ("uri", "goal", "group", "start", "vref")
OBSTACLE_KEYS = ("radius", "xy")
CAMERA_KEYS = ("radius", "rows")
FLIGHT_KEYS = ("height", "takeoff_seconds", "land_seconds", "start_tolerance",
               "position_seconds")
UNIT_TOLERANCE = 1e-3


class SwarmFileError(BridgeError):
    """A swarm file that cannot be flown; the message names the file and the field."""


@dataclass(frozen=True)
class DroneSpec:
    """One Crazyflie of the swarm; its index is its telemetry robot number (``cf<i>``)."""

    index: int
    uri: str
    goal: tuple[float, float, float]
    group: int = 0
    start: tuple[float, float, float] | None = None
    vref: tuple[float, float, float] = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class FlightSettings:
    """Take-off height and durations, how far (xy) a drone may stand from its ``start``, and
    the time to fly to an airborne start."""

    height: float = 1.0
    takeoff_seconds: float = 2.0
    land_seconds: float = 3.0
    start_tolerance: float = 0.3
    position_seconds: float = 2.0


@dataclass(frozen=True)
class SwarmSpec:
    """A checked swarm file (or the same built from command-line options)."""

    behavior: str
    bundle: Path
    drones: tuple[DroneSpec, ...]
    side: float = 0.5
    steer: bool = True
    obstacles: tuple[tuple[float, float], ...] = ()
    obstacle_radius: float = 0.3
    cameras: tuple[tuple[float, float, float, float], ...] = ()
    camera_radius: float = 2.5
    flight: FlightSettings = field(default_factory=FlightSettings)
    path: Path | None = None

    @property
    def uris(self) -> list[str]:
        """The drones' URIs in index order."""
        return [d.uri for d in self.drones]

    def world(self) -> dict[str, Any]:
        """The telemetry ``world`` of this setup (obstacles, cameras, goals)."""
        return {"obstacles": [list(o) for o in self.obstacles],
                "obstacle_radius": self.obstacle_radius,
                "cameras": [list(c) for c in self.cameras], "camera_radius": self.camera_radius,
                "goals": [list(d.goal) for d in self.drones]}


class _Checker:
    """Field checks that name the file and the field."""

    def __init__(self, where: str) -> None:
        self.where = where

    def fail(self, name: str, message: str) -> SwarmFileError:
        return SwarmFileError(f"{self.where}: {name}: {message}")

    def keys(self, table: dict[str, Any], name: str, accepted: tuple[str, ...]) -> None:
        unknown = sorted(set(table) - set(accepted))
        if unknown:
            where = f"{name}: " if name else ""
            raise SwarmFileError(f"{self.where}: {where}unknown field(s) {', '.join(unknown)}; "
                                 f"accepted: {', '.join(accepted)}")

    def number(self, value: Any, name: str, *, positive: bool = False,
               minimum: float | None = None) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float) or \
                not math.isfinite(value):
            raise self.fail(name, f"expected a finite number, got {value!r}")
        if positive and value <= 0:
            raise self.fail(name, f"must be > 0, got {value!r}")
        if minimum is not None and value < minimum:
            raise self.fail(name, f"must be >= {minimum:g}, got {value!r}")
        return float(value)

    def vector(self, value: Any, name: str, length: int, what: str) -> tuple[float, ...]:
        if not isinstance(value, list) or len(value) != length:
            raise self.fail(name, f"expected {length} numbers {what}, got {value!r}")
        return tuple(self.number(v, f"{name}[{i}]") for i, v in enumerate(value))

    def integer(self, value: Any, name: str, low: int, high: int) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
            raise self.fail(name, f"expected an integer from {low} to {high}, got {value!r}")
        return value

    def table(self, value: Any, name: str) -> dict[str, Any]:
        if not isinstance(value, dict):
            raise self.fail(name, f"expected a table ([{name}]), got {value!r}")
        return value


def _bundle_path(value: Any, file: Path, check: _Checker) -> Path:
    if not isinstance(value, str) or not value:
        raise check.fail("bundle", f"expected the bundle directory as a string, got {value!r}")
    path = Path(value).expanduser()
    if path.is_absolute():
        candidates = [path]
    else:
        candidates = [file.parent / path, Path.cwd() / path]
    for candidate in candidates:
        if candidate.is_dir():
            return candidate.resolve()
    tried = " or ".join(str(c) for c in candidates)
    raise check.fail("bundle", f"no bundle directory {value!r} (tried {tried}); expected a "
                               "directory such as clae_sdk/artifacts/velocity/clae")


def _drones(value: Any, check: _Checker) -> tuple[DroneSpec, ...]:
    if not isinstance(value, list) or not value:
        raise check.fail("drones", "expected at least one [[drones]] table with uri and goal")
    drones, seen = [], {}
    for i, raw in enumerate(value):
        name = f"drones[{i}]"
        raw = check.table(raw, name)
        check.keys(raw, name, DRONE_KEYS)
        for required in ("uri", "goal"):
            if required not in raw:
                raise check.fail(name, f"missing field {required!r}")
        uri = raw["uri"]
        if not isinstance(uri, str) or not URI.match(uri):
            raise check.fail(f"{name}.uri", "expected a cflib URI such as "
                                            f"radio://0/80/2M/E7E7E7E7E7 or udp://127.0.0.1:19850, "
                                            f"got {uri!r}")
        if uri in seen:
            raise check.fail(f"{name}.uri", f"{uri} is also drones[{seen[uri]}].uri")
        seen[uri] = i
        goal = check.vector(raw["goal"], f"{name}.goal", 3, "[x, y, z] (m)")
        start = raw.get("start")
        drones.append(DroneSpec(
            index=i, uri=uri, goal=goal,  # type: ignore[arg-type]
            group=check.integer(raw.get("group", 0), f"{name}.group", 0, 255),
            start=None if start is None else check.vector(start, f"{name}.start", 3,
                                                          "[x, y, z] (m)"),  # type: ignore
            vref=check.vector(raw.get("vref", [0.0, 0.0, 0.0]), f"{name}.vref", 3,
                              "[vx, vy, vz] (m/s)")))  # type: ignore[arg-type]
    return tuple(drones)


def _listed(table: dict, key: str, section: str, what: str, limit: int,
            check: _Checker) -> list:
    """``table[key]`` (default empty), a list of at most ``limit`` items (the firmware's
    capacity), else an error naming ``section.key``."""
    items = table.get(key, [])
    if not isinstance(items, list):
        raise check.fail(f"{section}.{key}", f"expected a list of {what}, got {items!r}")
    if len(items) > limit:
        raise check.fail(f"{section}.{key}", f"{len(items)} {section}; the firmware holds at "
                                             f"most {limit}")
    return items


def _obstacles(value: Any, check: _Checker, limit: int) -> tuple[tuple, float]:
    table = check.table(value, "obstacles")
    check.keys(table, "obstacles", OBSTACLE_KEYS)
    radius = check.number(table.get("radius", 0.3), "obstacles.radius", positive=True)
    xy = _listed(table, "xy", "obstacles", "[x, y] pairs", limit, check)
    rows = tuple(check.vector(p, f"obstacles.xy[{i}]", 2, "[x, y] (m)")
                 for i, p in enumerate(xy))
    return rows, radius


def _cameras(value: Any, check: _Checker, limit: int) -> tuple[tuple, float]:
    table = check.table(value, "cameras")
    check.keys(table, "cameras", CAMERA_KEYS)
    radius = check.number(table.get("radius", 2.5), "cameras.radius", positive=True)
    rows = _listed(table, "rows", "cameras", "[x, y, fx, fy] rows", limit, check)
    out = []
    for i, row in enumerate(rows):
        name = f"cameras.rows[{i}]"
        x, y, fx, fy = check.vector(row, name, 4, "[x, y, facing x, facing y]")
        if abs(math.hypot(fx, fy) - 1.0) > UNIT_TOLERANCE:
            raise check.fail(name, f"the facing vector ({fx:g}, {fy:g}) must have length 1 "
                                   "(the core does not normalise it)")
        out.append((x, y, fx, fy))
    return tuple(out), radius


def _flight(value: Any, check: _Checker) -> FlightSettings:
    table = check.table(value, "flight")
    check.keys(table, "flight", FLIGHT_KEYS)
    defaults = FlightSettings()
    return FlightSettings(**{key: check.number(table.get(key, getattr(defaults, key)),
                                               f"flight.{key}", positive=True)
                             for key in FLIGHT_KEYS})


def check_behavior(spec: SwarmSpec, where: str) -> None:
    """What a behavior needs of the swarm: formation groups of at least 4 drones, a camera
    for stealth."""
    check = _Checker(where)
    if spec.behavior == "formation":
        sizes: dict[int, int] = {}
        for drone in spec.drones:
            sizes[drone.group] = sizes.get(drone.group, 0) + 1
        small = {g: n for g, n in sorted(sizes.items()) if n < FORMATION_GROUP_SIZE}
        if small:
            listed = ", ".join(f"group {g} has {n}" for g, n in small.items())
            raise check.fail("drones.group", f"behavior formation needs at least "
                                             f"{FORMATION_GROUP_SIZE} drones per group ({listed})")
    if spec.behavior == "stealth" and not spec.cameras:
        raise check.fail("cameras.rows", "behavior stealth needs at least one camera")


def parse_swarm(data: dict[str, Any], path: Path, *, max_obstacles: int = 32,
                max_cameras: int = 8) -> SwarmSpec:
    """Check the decoded TOML of ``path``; a ``SwarmSpec`` or a ``SwarmFileError``."""
    check = _Checker(str(path))
    check.keys(data, "", TOP_KEYS)
    for required in ("behavior", "bundle", "drones"):
        if required not in data:
            raise check.fail(required, "missing (required)")
    behavior = data["behavior"]
    if behavior not in BEHAVIORS:
        raise check.fail("behavior", f"{behavior!r} is not one of {', '.join(BEHAVIORS)}")
    steer = data.get("steer", True)
    if not isinstance(steer, bool):
        raise check.fail("steer", f"expected true or false, got {steer!r}")
    obstacles, obstacle_radius = ((), 0.3)
    if "obstacles" in data:
        obstacles, obstacle_radius = _obstacles(data["obstacles"], check, max_obstacles)
    cameras, camera_radius = ((), 2.5)
    if "cameras" in data:
        cameras, camera_radius = _cameras(data["cameras"], check, max_cameras)
    spec = SwarmSpec(
        behavior=behavior, bundle=_bundle_path(data["bundle"], path, check),
        drones=_drones(data["drones"], check),
        side=check.number(data.get("side", 0.5), "side", positive=True), steer=steer,
        obstacles=obstacles, obstacle_radius=obstacle_radius, cameras=cameras,
        camera_radius=camera_radius,
        flight=_flight(data["flight"], check) if "flight" in data else FlightSettings(),
        path=path)
    check_behavior(spec, str(path))
    return spec


def _read_toml(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise SwarmFileError(f"{path}: no such swarm file")
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise SwarmFileError(f"{path}: not valid TOML ({exc})") from None
    except UnicodeDecodeError:
        raise SwarmFileError(f"{path}: not a UTF-8 text file") from None


def load_swarm(path: Path | str, *, max_obstacles: int = 32, max_cameras: int = 8) -> SwarmSpec:
    """Read and check a swarm file."""
    path = Path(path)
    return parse_swarm(_read_toml(path), path, max_obstacles=max_obstacles,
                       max_cameras=max_cameras)


def swarm_uris(path: Path | str) -> list[str]:
    """Only the drones' URIs of a swarm file, checking nothing else: ``clae hw stop`` must
    work even when the rest of the file (the bundle, say) is broken."""
    path = Path(path)
    data = _read_toml(path)
    check = _Checker(str(path))
    drones = data.get("drones")
    if not isinstance(drones, list) or not drones:
        raise check.fail("drones", "expected at least one [[drones]] table with a uri")
    uris = []
    for i, raw in enumerate(drones):
        uri = raw.get("uri") if isinstance(raw, dict) else None
        if not isinstance(uri, str) or not URI.match(uri):
            raise check.fail(f"drones[{i}].uri", f"expected a cflib URI, got {uri!r}")
        uris.append(uri)
    return uris
