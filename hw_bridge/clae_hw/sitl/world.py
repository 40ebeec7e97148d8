"""``SimWorld``: the bodies of N software Crazyflies in one SDK simulator, their steering the
onboard C core, so ``clae hw sim`` flies what the firmware would fly.

One thread steps the world at 100 Hz (paced to the wall clock; the drones' clocks are the
world's ticks, so a slow machine slows the world down instead of changing its physics).
Each tick, drone by drone, ``CoreDrone.control`` does what the app's out-of-tree
controller does (``firmware/app/src/clae_app_controller.c``):

* ``clae.enable = 0``: the high-level commander flies it. That is kinematic here
  (``HoverModel``'s straight segments): the simulator's state of the drone is overwritten
  with the segment's pose, at rest attitude and hover thrust.
* ``clae.enable = 1``: the C core (``clae_sdk.export.host``, compiled from the deployed
  bundle) computes the motor actions from the drone's state, its neighbour table and the
  uploaded obstacles and cameras, and the simulator's dynamics fly the drone. Every drone
  hears every other drone's state each tick (the P2P broadcast, delivered within the tick).
* the watchdog lands, kinematically at ``clae.landVz``, when the estimate is lost (not
  finite, beyond ``clae.maxXY`` / ``clae.maxZ``), when the core reports a non-finite state
  or base-policy output, or when the ground link is lost (no heartbeat ``[5]`` on the app
  channel for ``clae.linkTmo`` ms once one has arrived); also with ``clae.enable = 0``
  while airborne and the link is lost. A landing started with steering on stays landed until
  ``clae.enable`` goes to 0; one started by the link ends when heartbeats return.

``record`` keeps every tick's states and who the core flew (``WorldRecord``), so the SDK
can simulate the same episode with its torch models (``clae_hw.sitl.replay``).
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from clae_hw.bridge.bundle import logged_edit_sources
from clae_hw.bridge.heartbeat import HEARTBEAT
from clae_hw.commands import Command, GoTo, Land, Stop, Takeoff
from clae_hw.sitl.clae_app import EDIT_FORM_IDS, LOG_PARAMS, ClaeAppModel
from clae_hw.sitl.hover import TICK_S
from clae_sdk.sim.rotation import yaw_matrix

TICK_MS = 10
MOTORS_OFF = -1.0                    # the action of zero motor force
GYRO_RANGE = math.radians(2000.0)    # rad/s: the BMI088's full scale; the simulator's rates
                                     # after a contact exceed it, a real gyro's reading cannot
LANDED_HEIGHT = 0.05
STOP_FLAGS = 0x0001 | 0x0040         # CLAE_FLAG_STATE_INVALID | CLAE_FLAG_BASE_NONFINITE
MODES = {"off": 0, "flying": 1, "landing": 2, "landed": 3}   # log claeCtl.mode
RECORD_TICKS = 60_000                # ten minutes of ticks are kept
MIN_PAUSE = 0.001                    # s the stepping thread pauses after every tick


@dataclass
class WorldRecord:
    """Ticks of a world: ``pos``/``vel``/``omega`` [T, N, 3], ``rot`` [T, N, 3, 3], ``motor``
    [T, N, 4] at the start of each tick, ``flown`` [T, N] (the core flew the drone during
    that tick), ``started`` [T, N] (its steering episode began at that tick)."""

    first_tick: int
    pos: np.ndarray
    vel: np.ndarray
    rot: np.ndarray
    omega: np.ndarray
    motor: np.ndarray
    flown: np.ndarray
    started: np.ndarray

    def state(self, t: int) -> dict[str, np.ndarray]:
        """The simulator state fields [N, ...] at row ``t``."""
        return {"pos": self.pos[t], "vel": self.vel[t], "rot": self.rot[t],
                "omega": self.omega[t], "motor": self.motor[t]}

    @classmethod
    def load(cls, path: Path) -> WorldRecord:
        """Read a ``save``d record."""
        with np.load(path) as data:
            return cls(int(data["first_tick"]), *(data[k] for k in (
                "pos", "vel", "rot", "omega", "motor", "flown", "started")))

    def save(self, path: Path) -> Path:
        """Write it as ``.npz``."""
        np.savez_compressed(path, first_tick=self.first_tick, pos=self.pos, vel=self.vel,
                            rot=self.rot, omega=self.omega, motor=self.motor,
                            flown=self.flown, started=self.started)
        return path


class CoreDrone(ClaeAppModel):
    """One software Crazyflie of a ``SimWorld``: the app's params, uploads, logs and
    controller modes; its body is row ``index`` of the world's simulator."""

    def __init__(self, world: SimWorld, index: int, params: Mapping[str, float],
                 ground: tuple[float, float, float], yaw_deg: float) -> None:
        super().__init__(params=params, start=ground, yaw_deg=yaw_deg, clock=world.seconds)
        self._lock = world.lock  # one lock for the world and all its drones
        self.world = world
        self.index = index
        self.mode = "off"
        self.landing_reason: str | None = None   # "link", "estimate" or "core"
        self.heard_ms: int | None = None
        self._landing: tuple[float, tuple[float, float, float], float] | None = None
        self._out: dict[str, Any] | None = None
        self.logs.update({"claeCtl.mode": 0, "claeCtl.linkLost": 0})

    # ------------------------------------------------------------ DroneModel
    def state(self) -> dict[str, float]:
        """The simulator's state of this drone (m, m/s, degrees)."""
        with self._lock:
            return dict(self.world.estimates[self.index])

    def on_command(self, command: Command) -> None:
        """High-level commands start from where the drone is now."""
        with self._lock:
            if isinstance(command, Takeoff | Land | GoTo | Stop):
                self.hold()
            super().on_command(command)

    def on_appchannel(self, data: bytes) -> None:
        """Uploads as the app applies them; ``[5]`` is the ground station's heartbeat."""
        with self._lock:
            if bytes(data[:1]) == bytes([HEARTBEAT]):
                self.heard_ms = self.world.now_ms
            super().on_appchannel(data)

    # ------------------------------------------------------------ controller
    def link_lost(self, now_ms: int) -> bool:
        """No heartbeat for ``clae.linkTmo`` ms once one has arrived (0: never lost)."""
        timeout = int(self.params.get("clae.linkTmo", 0))
        lost = self.heard_ms is not None and timeout > 0 and now_ms - self.heard_ms > timeout
        self.logs["claeCtl.linkLost"] = int(lost)
        return lost

    def estimate_lost(self, pos: np.ndarray, vel: np.ndarray) -> bool:
        """Not finite, or beyond ``clae.maxXY`` / ``clae.maxZ``."""
        if not (np.isfinite(pos).all() and np.isfinite(vel).all()):
            return True
        max_xy, max_z = self.params["clae.maxXY"], self.params["clae.maxZ"]
        return abs(pos[0]) > max_xy or abs(pos[1]) > max_xy or pos[2] > max_z

    def control(self, now_ms: int, pos: np.ndarray, vel: np.ndarray) -> str:
        """This tick's mode (the controller's transitions); ``"flying"``: the core flies it."""
        enable = bool(self.params["clae.enable"])
        link_lost = self.link_lost(now_ms)
        lost = self.estimate_lost(pos, vel)
        if not enable:
            if link_lost and self.mode == "off" and pos[2] > LANDED_HEIGHT:
                self.start_landing(now_ms, "link")
            elif not link_lost or self.mode == "off":
                if self.mode != "off":  # the commander again: hold here until it says more
                    self.hold()
                self.mode = "off"
        elif self.mode == "off":
            self.mode = "flying"
            self.world.core.reset_robot(self.index)  # a new episode: identity edit, tick 0
            self.world.started[self.index] = True
        if self.mode == "flying" and (lost or link_lost):
            self.start_landing(now_ms, "estimate" if lost else "link")
        self.logs["claeCtl.mode"] = MODES[self.mode]
        return self.mode

    def start_landing(self, now_ms: int, reason: str) -> None:
        """Descend at ``clae.landVz`` from where the drone is, level, to the floor."""
        pos, yaw = self.world.pose(self.index)
        self.mode = "landing"
        self.landing_reason = reason
        self._landing = (now_ms / 1000.0, pos, yaw)

    @property
    def landing_since(self) -> float | None:
        """World time (s) the last landing began (None: never)."""
        return None if self._landing is None else self._landing[0]

    def hold(self) -> None:
        """The high-level commander holds the drone where it is."""
        pos, yaw = self.world.pose(self.index)
        self.place(pos, math.degrees(yaw))  # segments keep degrees

    def advance(self) -> None:
        """The kinematic model's ticks, only while it flies the drone (the commander's
        flight); otherwise the world ticks the supervisor (``follow``)."""
        if self.mode == "off":
            super().advance()

    def follow(self, pos: tuple[float, float, float], yaw: float, motors_on: bool,
               acc_z: float) -> bool:
        """Tick the supervisor and commander up to now for a drone that something other
        than the kinematic model flies (the core, the app's landing), at ``pos`` / ``yaw``
        (rad); whether the supervisor lets its motors run."""
        with self._lock:
            self.motors_on, self.acc_z = motors_on, acc_z
            due = int(self._now() / TICK_S + 1e-9)
            while self._tick < due:
                self._tick += 1
                self.step_tick(kinematic=False)
            self._pos, self._yaw = list(pos), math.degrees(yaw)
            return self.supervisor.motors_may_run

    def kinematic_pose(self, t: float) -> tuple[tuple[float, ...], float, tuple[float, ...]]:
        """Position, yaw (rad) and velocity at ``t`` s of a drone the core does not fly:
        the app's own landing, or the kinematic model under the commander."""
        if self.mode in ("landing", "landed") and self._landing is not None:
            t0, (x, y, z0), yaw = self._landing
            speed = max(float(self.params["clae.landVz"]), 0.05)
            z = z0 - speed * (t - t0)
            if z < LANDED_HEIGHT or self.mode == "landed":
                self.mode = "landed"
                self.follow((x, y, 0.0), yaw, False, 1.0)
                return (x, y, 0.0), yaw, (0.0, 0.0, 0.0)
            self.follow((x, y, z), yaw, True, 1.0)
            return (x, y, z), yaw, (0.0, 0.0, -speed)
        with self._lock:
            self.advance()
            return tuple(self._pos), math.radians(self._yaw), tuple(self._vel)

    def targets(self) -> tuple[list[float], list[float]]:
        """Goal and v* from the params."""
        p = self.params
        return ([p["clae.goalX"], p["clae.goalY"], p["clae.goalZ"]],
                [p["clae.vrefX"], p["clae.vrefY"], p["clae.vrefZ"]])

    def steering_on(self) -> bool:
        """``clae.steer`` and ``clae.behavior`` name the compiled model's behavior."""
        return bool(self.params["clae.steer"]) and \
            int(self.params["clae.behavior"]) == self.world.core.dims["behavior"]

    def uploads(self) -> tuple:
        """The obstacle and camera lists this drone received, with their radii."""
        return ((tuple(self.obstacles), float(self.params["clae.obsR"])),
                (tuple(self.cameras), float(self.params["clae.camR"])))

    def publish(self, out: dict[str, Any], step_us: int) -> None:
        """Keep one core step's outputs for the app's log variables."""
        self._out = out
        logs = self.logs
        logs["claeCtl.flags"] = int(out["flags"])
        logs["claeCtl.nbrs"] = int(out["neighbors"])
        logs["claeTime.stepUs"] = step_us
        logs["claeTime.maxUs"] = max(int(logs.get("claeTime.maxUs", 0)), step_us)
        if out["steered"]:
            logs["claeTime.steerUs"] = step_us

    def log_value(self, name: str) -> float:
        """The app's log variables: edit params, selected latents and motor forces of the
        last core step; the rest as ``HoverModel`` serves them."""
        if name == "sitl.lagMs":  # the software swarm's own: its clock behind wall time
            return float(self.world.lag_ms)
        out = self._out
        if out is not None:
            for prefix, key in (("claeEdit.p", "params"), ("claeLat.l", "selected"),
                                ("claeCtl.f", "actions")):
                if name.startswith(prefix) and name[len(prefix):].isdigit():
                    values, index = out[key], int(name[len(prefix):])
                    if key == "params":  # the app's log layout of the edit params
                        sources = self.world.edit_sources
                        if index >= len(sources):
                            return 0.0
                        index = sources[index]
                    if index >= len(values):
                        return 0.0
                    if key == "actions":  # normalized force, as the app logs it
                        action = float(values[index])
                        return min(max((action + 1.0) / 2.0, 0.0), 1.0) \
                            if math.isfinite(action) else 0.0
                    return float(values[index])
        return super().log_value(name)


class SimWorld:
    """N drones of one SDK simulator episode (``scenario``, ``seed``, noise off), flown by
    the C core of ``bundle`` when steering is on. Drones stand on the floor below their
    scenario starts, facing as the scenario starts them. ``core_cache``: where the core
    library is built (once per bundle)."""

    def __init__(self, bundle: Path, scenario: str, seed: int, num_drones: int,
                 params: Mapping[str, float], *, core_cache: Path,
                 record: bool = True) -> None:
        from clae_sdk.export.host import compile_core
        from clae_sdk.sim.core import Simulator

        self.lock = threading.RLock()
        self.bundle, self.scenario, self.seed = Path(bundle), scenario, seed
        self.sim = Simulator(1, num_drones, scenario, noise=False, seed=seed)
        self.core = compile_core(self.bundle, core_cache)
        # which edit param each claeEdit.p log variable holds, as the app logs them
        self.edit_sources = logged_edit_sources(
            self.core.dims["k"], EDIT_FORM_IDS.get(self.core.dims["edit_form"], ""), LOG_PARAMS)
        self.core.swarm_reset(num_drones, int(params.get("clae.nbrTmo", 500)))
        self.tick = 0
        self.num_drones = num_drones
        self.hover_motor = float(self.sim.state.motor[0, 0, 0])
        self.started = [False] * num_drones
        self._loaded: tuple | None = None
        s = self.sim.state
        starts = s.starts[0].numpy()
        yaws = np.arctan2(s.rot[0, :, 1, 0].numpy(), s.rot[0, :, 0, 0].numpy())
        self.estimates: list[dict[str, float]] = [{} for _ in range(num_drones)]
        self.drones = [CoreDrone(self, i, params, (float(starts[i, 0]), float(starts[i, 1]), 0.0),
                                 math.degrees(float(yaws[i]))) for i in range(num_drones)]
        self._rows: deque[tuple] | None = deque(maxlen=RECORD_TICKS) if record else None
        self._first_recorded = 0
        self._apply_kinematics(range(num_drones), 0.0)
        self._thread: threading.Thread | None = None
        self._halt = threading.Event()
        self.overruns = 0

    # ------------------------------------------------------------ clocks and poses
    @property
    def now_ms(self) -> int:
        """The world's clock (every drone's): ticks x 10 ms."""
        return self.tick * TICK_MS

    def seconds(self) -> float:
        """The world's clock in seconds (the drones' ``HoverModel`` clock)."""
        return self.tick * TICK_MS / 1000.0

    def pose(self, i: int) -> tuple[tuple[float, float, float], float]:
        """Drone i's position and yaw (rad) now."""
        s = self.sim.state
        p = s.pos[0, i].tolist()
        return (p[0], p[1], p[2]), math.atan2(float(s.rot[0, i, 1, 0]), float(s.rot[0, i, 0, 0]))

    def goals(self) -> np.ndarray:
        """[N, 3] the scenario's goals."""
        return self.sim.state.goals[0].numpy().copy()

    # ------------------------------------------------------------ stepping
    def step(self) -> None:
        """One 10 ms tick of every drone."""
        with self.lock:
            now = self.now_ms
            s = self.sim.state
            pos, vel = s.pos[0].numpy().copy(), s.vel[0].numpy().copy()
            rot, omega = s.rot[0].numpy().copy(), s.omega[0].numpy().copy()
            motor = s.motor[0].numpy().copy()
            self.started = [False] * self.num_drones
            modes = [d.control(now, pos[i], vel[i]) for i, d in enumerate(self.drones)]
            flown = [i for i, mode in enumerate(modes) if mode == "flying"]
            actions = np.zeros((self.num_drones, 4), np.float32)
            if flown:
                self._core_step(flown, pos, vel, rot, omega, actions, now)
            for i in flown:  # the supervisor stops the motors whatever the core asks
                yaw = math.atan2(float(rot[i, 1, 0]), float(rot[i, 0, 0]))
                if not self.drones[i].follow(tuple(pos[i].tolist()), yaw, True,
                                             float(rot[i, 2, 2])):
                    actions[i] = MOTORS_OFF
            flying = np.array([i in flown and d.mode == "flying"
                               for i, d in enumerate(self.drones)])
            if self._rows is not None:
                self._rows.append((pos, vel, rot, omega, motor, flying, np.array(self.started)))
            self.sim.step(torch.from_numpy(actions).unsqueeze(0))
            self.tick += 1
            self._apply_kinematics(np.flatnonzero(~flying).tolist(), self.seconds())

    def _core_step(self, flown: list[int], pos, vel, rot, omega, actions, now: int) -> None:
        core, n = self.core, self.num_drones
        for i, drone in enumerate(self.drones):
            core.set_formation(i, int(drone.params["clae.group"]), float(drone.params["clae.side"]))
        core.hear_all(pos, vel, now)
        goals, v_refs = np.zeros((n, 3), np.float32), np.zeros((n, 3), np.float32)
        steer = np.zeros(n, np.int32)
        batches: dict[tuple, list[int]] = {}  # drones with the same uploads step together
        for i in flown:
            drone = self.drones[i]
            goals[i], v_refs[i] = drone.targets()
            steer[i] = drone.steering_on()
            batches.setdefault(drone.uploads(), []).append(i)
        for uploads, members in batches.items():
            self._load(uploads)
            active = np.zeros(n, np.int32)
            active[members] = 1
            started = time.perf_counter()
            gyro = np.clip(omega, -GYRO_RANGE, GYRO_RANGE)  # what a saturated gyro reads
            out = core.swarm_step_active(active, steer, pos, vel, rot, gyro, goals, v_refs,
                                         now)
            step_us = int((time.perf_counter() - started) * 1e6 / len(members))
            for i in members:
                drone = self.drones[i]
                drone.publish({k: v[i] for k, v in out.items()}, step_us)
                if out["flags"][i] & STOP_FLAGS:
                    drone.start_landing(now, "core")
                else:
                    actions[i] = out["actions"][i]

    def _load(self, uploads: tuple) -> None:
        """The core holds one obstacle and one camera list: load these uploads."""
        if self._loaded == uploads:
            return
        (obstacles, obstacle_radius), (cameras, camera_radius) = uploads
        self.core.set_obstacles(np.array(obstacles, np.float32).reshape(-1, 2), len(obstacles),
                                obstacle_radius)
        self.core.set_cameras(np.array(cameras, np.float32).reshape(-1, 4), len(cameras),
                              camera_radius)
        self._loaded = uploads

    def _apply_kinematics(self, drones, t: float) -> None:
        """Overwrite the simulator state of ``drones`` with their kinematic poses; refresh
        every drone's estimate."""
        drones = list(drones)
        if not drones:
            self._refresh_estimates()
            return
        s = self.sim.state
        values = {name: getattr(s, name).clone() for name in ("pos", "vel", "rot", "omega",
                                                              "motor")}
        for i in drones:
            pos, yaw, vel = self.drones[i].kinematic_pose(t)
            values["pos"][0, i] = torch.tensor(pos)
            values["vel"][0, i] = torch.tensor(vel)
            values["rot"][0, i] = yaw_matrix(torch.tensor(yaw))
            values["omega"][0, i] = 0.0
            values["motor"][0, i] = self.hover_motor
        self.sim.set_state(**values)
        self._refresh_estimates()

    def _refresh_estimates(self) -> None:
        s = self.sim.state
        pos, vel, rot = s.pos[0].tolist(), s.vel[0].tolist(), s.rot[0].numpy()
        for i in range(self.num_drones):
            r = rot[i]
            self.estimates[i] = {
                "x": pos[i][0], "y": pos[i][1], "z": pos[i][2],
                "vx": vel[i][0], "vy": vel[i][1], "vz": vel[i][2],
                "roll": math.degrees(math.atan2(float(r[2, 1]), float(r[2, 2]))),
                "pitch": math.degrees(math.asin(float(np.clip(-r[2, 0], -1.0, 1.0)))),
                "yaw": math.degrees(math.atan2(float(r[1, 0]), float(r[0, 0])))}

    # ------------------------------------------------------------ thread
    def start(self) -> None:
        """Step at 100 Hz on a thread of its own until ``close()``."""
        self._thread = threading.Thread(target=self._run, daemon=True, name="clae-hw-world")
        self._thread.start()

    def _run(self) -> None:
        period = TICK_MS / 1000.0
        deadline = time.monotonic()
        self._stepping = (deadline, self.tick, None)  # lag_ms counts from here
        try:
            while not self._halt.is_set():
                self.step()
                deadline += period
                wait = deadline - time.monotonic()
                if wait < -10 * period:  # far behind: drop the debt rather than race (the
                    self.overruns += 1   # world's clock stays behind: lag_ms says by how much)
                    deadline = time.monotonic()
                # even when behind, pause: the servers' thread needs the interpreter to send
                # the drones' log data (a world that never pauses starves it, and the ground
                # station then sees every link as lost)
                self._halt.wait(max(wait, MIN_PAUSE))
        finally:
            started, tick, _ = self._stepping
            self._stepping = (started, tick, time.monotonic())

    # (wall time the thread began stepping, the tick then, wall time it stopped or None)
    _stepping: tuple[float, int, float | None] | None = None

    @property
    def lag_ms(self) -> int:
        """How far the world's clock is behind wall time (ms, >= 0): wall time since the
        thread began stepping (to its end) minus the world time stepped since; 0 for a
        world stepped by hand. Served as the log variable ``sitl.lagMs``."""
        stepping = self._stepping
        if stepping is None:
            return 0
        started, tick, stopped = stepping
        wall_ms = ((stopped if stopped is not None else time.monotonic()) - started) * 1000.0
        return max(int(wall_ms) - (self.tick - tick) * TICK_MS, 0)

    def close(self) -> None:
        """Stop the stepping thread (again: nothing)."""
        self._halt.set()
        if self._thread is not None:
            self._thread.join(5.0)
            self._thread = None

    def record(self) -> WorldRecord:
        """The recorded ticks (the last ``RECORD_TICKS``)."""
        with self.lock:
            if not self._rows:
                raise ValueError("this world recorded nothing (record=False, or no tick yet)")
            rows = list(self._rows)
            first = self.tick - len(rows)
        columns = [np.stack(c) for c in zip(*rows, strict=True)]
        return WorldRecord(first, *columns)


def _number(value: float) -> str:
    return repr(float(value))


def swarm_file_text(world: SimWorld, uris: list[str], behavior: str) -> str:
    """A swarm file for ``clae hw deploy`` / ``fly`` that flies the world's episode: the
    drones' URIs, the scenario's goals, groups and (airborne) starts, its obstacles and
    cameras, the world's bundle."""
    s = world.sim.state
    starts, goals = s.starts[0].tolist(), s.goals[0].tolist()
    groups = [0] * world.num_drones if s.groups is None else s.groups.tolist()
    lines = [f"# the episode of clae hw sim: scenario {world.scenario!r}, seed {world.seed}",
             f'behavior = "{behavior}"', f"bundle = {json.dumps(str(world.bundle.resolve()))}",
             "side = 0.5", "steer = true", ""]
    for uri, start, goal, group in zip(uris, starts, goals, groups, strict=True):
        lines += ["[[drones]]", f'uri = "{uri}"',
                  f"goal = [{', '.join(map(_number, goal))}]", f"group = {int(group)}",
                  f"start = [{', '.join(map(_number, start))}]", ""]
    obstacles = s.obstacles[0].tolist()
    if obstacles:
        lines += ["[obstacles]", f"radius = {_number(s.obstacle_radius)}", "xy = [" + ", ".join(
            f"[{_number(x)}, {_number(y)}]" for x, y in obstacles) + "]", ""]
    if s.cameras is not None and len(s.cameras[0]):
        lines += ["[cameras]", f"radius = {_number(s.camera_radius)}", "rows = [" + ", ".join(
            "[" + ", ".join(map(_number, row)) + "]" for row in s.cameras[0].tolist()) + "]", ""]
    lines += ["[flight]", "height = 1.0", "takeoff_seconds = 2.0", "land_seconds = 3.0",
              "start_tolerance = 0.3", "position_seconds = 2.0", ""]
    return "\n".join(lines)
