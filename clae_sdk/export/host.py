"""The onboard C core compiled for the host (``make -C firmware host``), called through ctypes.

The firmware tests compare it with the torch models; the software Crazyflies of
``clae hw sim`` fly with it. ``compile_core(bundle, cache)`` exports a bundle's weights
header and builds the library once per weights hash."""

from __future__ import annotations

import ctypes
import subprocess
from pathlib import Path

import numpy as np

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"
_F = np.ctypeslib.ndpointer(np.float32, flags="C_CONTIGUOUS")
_I = np.ctypeslib.ndpointer(np.int32, flags="C_CONTIGUOUS")
_U = np.ctypeslib.ndpointer(np.uint32, flags="C_CONTIGUOUS")
DIM_NAMES = ("hidden", "feed_forward", "fused", "d_sae", "k", "P", "head_dim", "steer_obs",
             "steer_hidden", "behavior", "edit_form", "splice", "head_type", "check",
             "max_robots", "encoded", "selected_only", "action_repeat")


def build_host(weights: Path, build: Path) -> Path:
    """Compile the core with the header in ``weights`` into ``build/libclae_host.so``."""
    if not (FIRMWARE / "Makefile").is_file():
        raise FileNotFoundError(f"the firmware sources are not at {FIRMWARE} (the C core is "
                                "built from a checkout of the SDK's repository)")
    done = subprocess.run(["make", "-s", "-C", str(FIRMWARE), "host", f"WEIGHTS={weights}",
                           f"BUILD={build}"], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"host build failed:\n{done.stdout}\n{done.stderr}")
    return build / "libclae_host.so"


def compile_core(bundle: Path, cache: Path) -> HostCore:
    """The bundle's weights exported (once) and its core built (again only when the C
    sources changed) under ``cache/<bundle source hash>/``."""
    from clae_sdk.export.bundle import load_bundle
    from clae_sdk.export.firmware import HEADER_NAME, export_firmware, source_hashes

    digest, _ = source_hashes(load_bundle(bundle))
    weights = cache / digest[:16] / "weights"
    if not (weights / HEADER_NAME).is_file():
        export_firmware(bundle, weights)
    return HostCore(build_host(weights, cache / digest[:16] / "build"))  # make: if stale


def f32(x) -> np.ndarray:
    return np.ascontiguousarray(np.asarray(x, dtype=np.float32))


class HostCore:
    """Batched numpy calls into one compiled core (one model, one host swarm)."""

    def __init__(self, library: Path):
        self.lib = ctypes.CDLL(str(library))
        L = self.lib
        L.clae_host_dims.argtypes = [_I]
        L.clae_host_source_sha256.restype = ctypes.c_char_p
        L.clae_host_base.argtypes = [_F, ctypes.c_int, _F, _F]
        L.clae_host_actions.argtypes = [_F, ctypes.c_int, _F]
        L.clae_host_sae_encode.argtypes = [_F, ctypes.c_int, _F]
        L.clae_host_edit.argtypes = [_F, _F, ctypes.c_int, _F, _I]
        L.clae_host_steer.argtypes = [_F, ctypes.c_int, _F]
        L.clae_host_set_obstacles.argtypes = [_F, ctypes.c_int32, ctypes.c_float]
        L.clae_host_set_obstacles.restype = ctypes.c_uint32
        L.clae_host_set_obstacles_raw.argtypes = [_F, ctypes.c_int32, ctypes.c_float]
        L.clae_host_swarm_reset.argtypes = [ctypes.c_int, ctypes.c_uint32]
        L.clae_host_set_cameras.argtypes = [_F, ctypes.c_int32, ctypes.c_float]
        L.clae_host_set_cameras.restype = ctypes.c_uint32
        L.clae_host_set_cameras_raw.argtypes = [_F, ctypes.c_int32, ctypes.c_float]
        L.clae_host_swarm_set_formation.argtypes = [ctypes.c_int, ctypes.c_int32, ctypes.c_float]
        L.clae_host_swarm_hear.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_int32, _F, _F,
                                           ctypes.c_uint32]
        L.clae_host_head.argtypes = [ctypes.c_int, ctypes.c_int] + [_F] * 4 + [
            ctypes.c_uint32, _F, _U]
        L.clae_host_swarm_reset_robot.argtypes = [ctypes.c_int]
        L.clae_host_swarm_hear_all.argtypes = [ctypes.c_int, _F, _F, ctypes.c_uint32]
        L.clae_host_swarm_set_tick.argtypes = [ctypes.c_int, ctypes.c_uint32]
        L.clae_host_swarm_set_memory.argtypes = [ctypes.c_int, ctypes.c_uint32, _F, _F]
        L.clae_host_robot_step.argtypes = [ctypes.c_int] + [_F] * 6 + [
            ctypes.c_uint32, ctypes.c_int] + [_F] * 6 + [_I, _I]
        L.clae_host_robot_step.restype = ctypes.c_uint32
        L.clae_host_swarm_step.argtypes = [ctypes.c_int] + [_F] * 6 + [
            ctypes.c_uint32, ctypes.c_int] + [_F] * 6 + [_I, _I, _U]
        L.clae_host_swarm_step_active.argtypes = [ctypes.c_int, _I, _I] + [_F] * 6 + [
            ctypes.c_uint32] + [_F] * 6 + [_I, _I, _U]
        L.clae_host_tanh.argtypes = [_F, ctypes.c_int, _F]
        L.clae_host_exp.argtypes = [_F, ctypes.c_int, _F]
        L.clae_host_rot_from_quat.argtypes = [_F, ctypes.c_int, _F]
        L.clae_host_forces.argtypes = [_F, ctypes.c_int, _F]
        dims = np.zeros(len(DIM_NAMES), np.int32)
        L.clae_host_dims(dims)
        self.dims = dict(zip(DIM_NAMES, (int(v) for v in dims), strict=True))

    @property
    def source_sha256(self) -> str:
        return self.lib.clae_host_source_sha256().decode()

    def base(self, obs) -> tuple[np.ndarray, np.ndarray]:
        obs = f32(obs).reshape(-1, 40)
        fused = np.zeros((len(obs), self.dims["fused"]), np.float32)
        actions = np.zeros((len(obs), 4), np.float32)
        self.lib.clae_host_base(obs, len(obs), fused, actions)
        return fused, actions

    def actions(self, x) -> np.ndarray:
        x = f32(x)
        out = np.zeros((len(x), 4), np.float32)
        self.lib.clae_host_actions(x, len(x), out)
        return out

    def sae_encode(self, x) -> np.ndarray:
        """Every latent of a dense SAE, or the k selected ones (in the steering order)."""
        x = f32(x)
        out = np.zeros((len(x), self.dims["encoded"]), np.float32)
        self.lib.clae_host_sae_encode(x, len(x), out)
        return out

    def edit(self, x, params) -> tuple[np.ndarray, np.ndarray]:
        x, params = f32(x), f32(params)
        out = np.zeros_like(x)
        applied = np.zeros(len(x), np.int32)
        self.lib.clae_host_edit(x, params, len(x), out, applied)
        return out, applied

    def steer(self, obs) -> np.ndarray:
        obs = f32(obs)
        out = np.zeros((len(obs), self.dims["P"]), np.float32)
        self.lib.clae_host_steer(obs, len(obs), out)
        return out

    def _set_list(self, kind: str, rows, width: int, count: int, radius: float,
                  raw: bool) -> int:
        """``clae_host_set_<kind>`` (checked; its flags) or ``..._raw`` (stored as given)."""
        rows = f32(np.zeros((1, width)) if len(rows) == 0 else rows).reshape(-1)
        if raw:
            getattr(self.lib, f"clae_host_set_{kind}_raw")(rows, count, radius)
            return 0
        return int(getattr(self.lib, f"clae_host_set_{kind}")(rows, count, radius))

    def set_obstacles(self, xy, count: int, radius: float, raw: bool = False) -> int:
        """The obstacles every robot sees, rows ``(x, y)``; returns the flags."""
        return self._set_list("obstacles", xy, 2, count, radius, raw)

    def set_cameras(self, rows, count: int, radius: float, raw: bool = False) -> int:
        """The cameras every robot sees, rows ``(x, y, fx, fy)``; returns the flags."""
        return self._set_list("cameras", rows, 4, count, radius, raw)

    def swarm_reset(self, n: int, timeout_ms: int = 0) -> None:
        """n robots with empty tables, identity params, group 0 and s* = 0.5 m."""
        assert self.lib.clae_host_swarm_reset(n, timeout_ms) == 0

    def set_formation(self, i: int, group: int, side: float) -> None:
        """Robot i's own formation group and s* (what swarm_step broadcasts for it)."""
        self.lib.clae_host_swarm_set_formation(i, group, side)

    def hear(self, i: int, j: int, pos, vel, now_ms: int, group: int = 0) -> int:
        return self.lib.clae_host_swarm_hear(i, j, group, f32(pos), f32(vel), now_ms)

    def head(self, behavior: int, i: int, pos, vel, goal, v_ref=(0.0, 0.0, 0.0),
             now_ms: int = 0) -> tuple[np.ndarray, int]:
        """The C head of behavior id ``behavior`` for robot i (its neighbour table, the
        shared cameras) and the flags it raised."""
        head = np.zeros(64, np.float32)
        flags = np.zeros(1, np.uint32)
        dim = self.lib.clae_host_head(behavior, i, f32(pos), f32(vel), f32(goal), f32(v_ref),
                                      now_ms, head, flags)
        assert dim > 0, f"the core has no head for behavior id {behavior}"
        return head[:dim], int(flags[0])

    def reset_robot(self, i: int) -> None:
        """Robot i starts an episode: identity params, steering tick 0."""
        self.lib.clae_host_swarm_reset_robot(i)

    def hear_all(self, pos, vel, now_ms: int) -> None:
        """Every robot hears every other one (P2P), positions / velocities [n, 3]."""
        pos = f32(pos)
        self.lib.clae_host_swarm_hear_all(len(pos), pos, f32(vel), now_ms)

    def set_tick(self, i: int, tick: int) -> None:
        """Robot i's steered-step counter (the actor acts when tick % action_repeat == 0)."""
        self.lib.clae_host_swarm_set_tick(i, tick)

    def set_memory(self, i: int, tick: int, params, held) -> None:
        """Robot i's steering memory: its tick, the params its next observation shows and
        the params it holds (``[P]`` each), e.g. to resume it after a refused step."""
        self.lib.clae_host_swarm_set_memory(i, tick, f32(params), f32(held))

    def _outputs(self, n: int) -> dict[str, np.ndarray]:
        d = self.dims
        return {"obs": np.zeros((n, 40), np.float32),
                "fused": np.zeros((n, d["fused"]), np.float32),
                "edited": np.zeros((n, d["fused"]), np.float32),
                "selected": np.zeros((n, max(d["k"], 1)), np.float32),
                "params": np.zeros((n, max(d["P"], 1)), np.float32),
                "actions": np.zeros((n, 4), np.float32),
                "neighbors": np.zeros(n, np.int32), "steered": np.zeros(n, np.int32)}

    def robot_step(self, i: int, pos, vel, rot, omega, goal, v_ref, now_ms: int,
                   steer: bool = True) -> dict[str, np.ndarray]:
        out = self._outputs(1)
        flags = self.lib.clae_host_robot_step(
            i, f32(pos), f32(vel), f32(rot), f32(omega), f32(goal), f32(v_ref), now_ms,
            int(steer), out["obs"], out["fused"], out["edited"], out["selected"],
            out["params"], out["actions"], out["neighbors"], out["steered"])
        out = {k: v[0] for k, v in out.items()}
        out["flags"] = int(flags)
        return out

    def swarm_step(self, pos, vel, rot, omega, goal, v_ref, now_ms: int,
                   steer: bool = True) -> dict[str, np.ndarray]:
        n = len(pos)
        out = self._outputs(n)
        flags = np.zeros(n, np.uint32)
        self.lib.clae_host_swarm_step(
            n, f32(pos), f32(vel), f32(rot).reshape(n, 9), f32(omega), f32(goal), f32(v_ref),
            now_ms, int(steer), out["obs"], out["fused"], out["edited"], out["selected"],
            out["params"], out["actions"], out["neighbors"], out["steered"], flags)
        out["flags"] = flags
        return out

    def swarm_step_active(self, active, steer, pos, vel, rot, omega, goal, v_ref,
                          now_ms: int) -> dict[str, np.ndarray]:
        """One step of the robots with ``active[i]`` (steering where ``steer[i]``), without
        hearing (``hear_all`` first); outputs [n, ...] (zeros for inactive rows)."""
        n = len(pos)
        out = self._outputs(n)
        flags = np.zeros(n, np.uint32)
        self.lib.clae_host_swarm_step_active(
            n, np.ascontiguousarray(active, np.int32), np.ascontiguousarray(steer, np.int32),
            f32(pos), f32(vel), f32(rot).reshape(n, 9), f32(omega), f32(goal), f32(v_ref),
            now_ms, out["obs"], out["fused"], out["edited"], out["selected"], out["params"],
            out["actions"], out["neighbors"], out["steered"], flags)
        out["flags"] = flags
        return out

    def _each(self, fn, x) -> np.ndarray:
        """``fn(x, n, y)`` of a scalar kernel over a float32 array ``x``."""
        x = f32(x)
        y = np.zeros_like(x)
        fn(x, len(x), y)
        return y

    def tanh(self, x) -> np.ndarray:
        return self._each(self.lib.clae_host_tanh, x)

    def rot_from_quat(self, q) -> np.ndarray:
        q = f32(q).reshape(-1, 4)
        rot = np.zeros((len(q), 9), np.float32)
        self.lib.clae_host_rot_from_quat(q, len(q), rot)
        return rot.reshape(-1, 3, 3)

    def forces(self, actions) -> np.ndarray:
        return self._each(self.lib.clae_host_forces, actions)

    def exp(self, x) -> np.ndarray:
        return self._each(self.lib.clae_host_exp, x)
