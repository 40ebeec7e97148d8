"""The firmware names the bridge uses, read from the app source so they never drift.

Params and log variables are found by the C variable they point at
(``&clae_app_settings.goal[0]`` -> ``clae.goalX``), as ``clae_hw.appsource`` parses them
from ``firmware/app/src/clae_app_params.c``; a renamed param is followed, a removed one is
an error naming the source file. Behavior ids come from the C constants the exporter names
(``clae_sdk.export.limits.BEHAVIORS``), resolved in the app's and the core's headers.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from clae_hw.appsource import AppDeclarations, default_source, parse_app_source
from clae_hw.bridge.errors import BridgeError

SETTINGS = "clae_app_settings"
TELEMETRY = "clae_app_telemetry"
#: the read-only uint32 param of the weights' source hash (first 4 bytes of the exported
#: header's CLAE_MODEL_SOURCE_SHA256, big-endian); a static of the app, not a settings field
WEIGHTS_HASH = "clae.wHash"
#: standard firmware params the bridge sets (not in the app source)
HIGH_LEVEL = "commander.enHighLevel"
CONTROLLER = "stabilizer.controller"
OOT_CONTROLLER = 6  # the firmware's out-of-tree controller id (firmware/README.md)
STATE = ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "stateEstimate.vx",
         "stateEstimate.vy", "stateEstimate.vz", "stateEstimate.roll", "stateEstimate.pitch",
         "stateEstimate.yaw")
VBAT = "pm.vbat"

# struct fields of clae_app_settings the bridge writes
_SCALARS = {"enable": "enable", "steer": "steer", "behavior": "behavior",
            "target_source": "target_src", "group": "group", "side": "side",
            "obstacle_radius": "obstacle_radius", "camera_radius": "camera_radius"}
_VECTORS = {"goal": "goal", "vref": "v_ref"}


@dataclass(frozen=True)
class AppNames:
    """Param and log-variable names of one app source."""

    source: Path
    params: dict[str, str]          # bridge field -> group.name ("goal.0" -> "clae.goalX")
    edit_params: tuple[str, ...]    # claeEdit.p0.. in index order
    latents: tuple[str, ...]        # claeLat.l0..
    forces: tuple[str, ...]         # claeCtl.f0..f3
    mode: str                       # claeCtl.mode
    flags: str                      # claeCtl.flags
    obstacles: str                  # claeCtl.obstacles (count in use)
    cameras: str                    # claeCtl.cameras
    behaviors: dict[str, int]       # SDK behavior name -> clae.behavior value
    max_obstacles: int
    max_cameras: int
    declarations: AppDeclarations

    def param(self, field: str) -> str:
        """The param of a bridge field (``goal.0``, ``side``, ...)."""
        return self.params[field]

    def param_type(self, name: str) -> int:
        """The TOC type byte of an app param (its low nibble is cflib's type key)."""
        for entry in self.declarations.params:
            if entry.full_name == name:
                return entry.type & 0x0F
        raise KeyError(name)

    def vector(self, field: str) -> tuple[str, str, str]:
        """The three params of ``goal`` or ``vref``."""
        return (self.params[f"{field}.0"], self.params[f"{field}.1"], self.params[f"{field}.2"])


def enable_param(path: Path | str | None = None) -> tuple[str, int]:
    """``(name, type key)`` of the param at ``clae_app_settings.enable``, read from the app
    source without anything else (the emergency stop needs only this)."""
    source = Path(path) if path is not None else default_source()
    app = parse_app_source(source)
    for entry in app.params:
        if app.param_addresses.get(entry.full_name) == f"{SETTINGS}.enable":
            return entry.full_name, entry.type & 0x0F
    raise BridgeError(f"{source}: no param points at &{SETTINGS}.enable")


def _indexed(addresses: dict[str, str], base: str, where: Path) -> tuple[str, ...]:
    found: dict[int, str] = {}
    for addr, name in addresses.items():
        if addr.startswith(base + "[") and addr.endswith("]"):
            try:
                found[int(addr[len(base) + 1:-1])] = name
            except ValueError:
                continue
    if not found:
        raise BridgeError(f"{where}: no log variable points into {base}[]")
    return tuple(found[i] for i in sorted(found))


def load_names(path: Path | str | None = None) -> AppNames:
    """The names declared by the app source (``default_source()`` unless given);
    ``BridgeError`` naming the file and the struct field that no param points at."""
    from clae_sdk.export.limits import BEHAVIORS, LIMITS

    source = Path(path) if path is not None else default_source()
    app = parse_app_source(source)
    params_at = {addr: name for name, addr in app.param_addresses.items()}
    logs_at = {addr: name for name, addr in app.log_addresses.items()}

    def param_at(field: str) -> str:
        addr = f"{SETTINGS}.{field}"
        if addr not in params_at:
            raise BridgeError(f"{source}: no param points at &{addr} (the bridge sets it)")
        return params_at[addr]

    def log_at(field: str) -> str:
        addr = f"{TELEMETRY}.{field}"
        if addr not in logs_at:
            raise BridgeError(f"{source}: no log variable points at &{addr}")
        return logs_at[addr]

    params = {key: param_at(field) for key, field in _SCALARS.items()}
    for key, field in _VECTORS.items():
        for i in range(3):
            params[f"{key}.{i}"] = param_at(f"{field}[{i}]")
    behaviors = {}
    for name, (constant, _) in BEHAVIORS.items():
        value = app.constant(constant)
        if value is None:
            raise BridgeError(f"{source}: the constant {constant} (behavior {name}) is not "
                              "defined in the app's or the core's headers")
        behaviors[name] = int(value)
    max_obstacles = app.constant("CLAE_MAX_OBSTACLES")
    max_cameras = app.constant("CLAE_MAX_CAMERAS")
    return AppNames(
        source=source, params=params,
        edit_params=_indexed(logs_at, f"{TELEMETRY}.params", source),
        latents=_indexed(logs_at, f"{TELEMETRY}.latents", source),
        forces=_indexed(logs_at, f"{TELEMETRY}.forces", source),
        mode=log_at("mode"), flags=log_at("flags"), obstacles=log_at("obstacles"),
        cameras=log_at("cameras"), behaviors=behaviors,
        max_obstacles=int(max_obstacles if max_obstacles is not None
                          else LIMITS["CLAE_MAX_OBSTACLES"]),
        max_cameras=int(max_cameras if max_cameras is not None
                        else LIMITS["CLAE_MAX_CAMERAS"]),
        declarations=app)
