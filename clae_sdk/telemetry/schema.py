"""The versioned telemetry payload schema and its two encodings (JSON and struct-packed binary).

Every payload is a flat message dict that starts with ``v`` (schema version), ``enc``
(``json`` or ``binary``) and ``kind`` (``state``, ``episode``, ``world`` or ``config``).
JSON payloads are that dict as UTF-8 JSON (state vectors with 7 significant digits).
Binary payloads start with the header
``<4sBBB``: magic ``b"CLAE"``, version, encoding id (1) and kind id; a ``state`` body is
packed with :data:`_STATE` then ``k`` float32 gains, ``k`` float32 offsets and ``k`` int32
latent indices; other kinds carry their fields as UTF-8 JSON after the header.
:func:`decode` turns both back into the same dict and raises :class:`SchemaError` on
anything malformed or of another version. See ``docs/telemetry.md``.
"""

from __future__ import annotations

import itertools
import json
import math
import struct
from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any

import numpy as np

SCHEMA_VERSION = 1
ENCODINGS = ("json", "binary")
KINDS = ("state", "episode", "world", "config")
ROOM = [[-5.0, 5.0], [-5.0, 5.0], [0.0, 10.0]]
MAGIC = b"CLAE"
BINARY_ID = 1
VECTORS = {"pos": 3, "vel": 3, "goal": 3, "thrusts": 4}
EDITS = ("gains", "offsets", "latents")
_FLOATS = (*VECTORS, "gains", "offsets")
_VECTOR_SIZE = sum(VECTORS.values())

_HEADER = struct.Struct("<4sBBB")
_STATE = struct.Struct("<HIQd?H13f")  # robot, env, seq, t, collision, k, pos vel goal thrusts
_KIND_IDS = {kind: i + 1 for i, kind in enumerate(KINDS)}
_KIND_NAMES = {i: kind for kind, i in _KIND_IDS.items()}
_JSON = json.JSONEncoder(separators=(",", ":"))  # reused: json.dumps(..., separators) is slow
_NUMBER_TYPES = {int, float}
_REQUIRED = {"episode": {"metrics": dict}, "world": {"obstacles": list}, "config": {"config": dict}}


class SchemaError(ValueError):
    """A payload that is malformed, of an unknown encoding or of another schema version."""


def encode(message: Mapping[str, Any], encoding: str = "json") -> bytes:
    """The payload bytes of ``message`` (a dict with ``kind``) in ``encoding``."""
    if encoding not in ENCODINGS:
        raise ValueError(f"unknown telemetry encoding {encoding!r}; use one of {ENCODINGS}")
    if message["kind"] == "state":
        values = {name: [message[name]] for name in (*_FLOATS, "latents", "collision")}
        return encode_states(message["t"], message["env"], [message["robot"]], [message["seq"]],
                             values, encoding)[0]
    body = {"v": SCHEMA_VERSION, "enc": encoding, **message}
    body["v"], body["enc"] = SCHEMA_VERSION, encoding
    if encoding == "json":
        return _JSON.encode(body).encode()
    header = _HEADER.pack(MAGIC, SCHEMA_VERSION, BINARY_ID, _KIND_IDS[body["kind"]])
    rest = {k: v for k, v in body.items() if k not in ("v", "enc", "kind")}
    return header + _JSON.encode(rest).encode()


def encode_states(t: float, env: int, robots: Sequence[int], seqs: Sequence[int],
                  values: Mapping[str, Any], encoding: str = "json") -> list[bytes]:
    """The ``state`` payloads of several robots of one env at sim time ``t``, in one go.

    ``values`` maps ``pos``, ``vel``, ``goal`` [n, 3], ``thrusts`` [n, 4], ``gains``,
    ``offsets`` [n, k], ``latents`` [k] or [n, k] and ``collision`` [n] to numpy arrays,
    torch tensors or nested lists. JSON vector entries carry 7 significant digits (about
    float32 precision); binary vectors are float32.
    """
    t = float(t)  # %r of a numpy scalar is not JSON
    floats = _concatenate([values[name] for name in _FLOATS])
    rows = floats.tolist()
    latents = values["latents"]
    latents = latents.tolist() if hasattr(latents, "tolist") else list(latents)
    if not latents or not isinstance(latents[0], list):  # [k]: the same for every robot
        latents = [latents] * len(rows)
    collision = values["collision"]
    collision = collision.tolist() if hasattr(collision, "tolist") else list(collision)
    k = (floats.shape[1] - _VECTOR_SIZE) // 2
    if any(len(row) != k for row in latents):
        raise ValueError("gains, offsets and latents must have the same length")
    if encoding == "binary":
        packer = _binary_state(k)
        return [packer.pack(MAGIC, SCHEMA_VERSION, BINARY_ID, _KIND_IDS["state"], robot, env,
                            seqs[i], t, collision[i], k, *rows[i], *latents[i])
                for i, robot in enumerate(robots)]
    finite = all(map(math.isfinite, itertools.chain.from_iterable(rows)))
    template = _json_state(k, "%.7g" if finite else "%s")
    return [(template % (robot, env, seqs[i], t, *(rows[i] if finite else map(_number, rows[i])),
                         *latents[i], "true" if collision[i] else "false")).encode()
            for i, robot in enumerate(robots)]


def decode(data: bytes) -> dict[str, Any]:
    """The message dict of a payload; :class:`SchemaError` if it cannot be trusted."""
    if data[:1] == b"{":
        message = _decode_json(data)
    elif data[:4] == MAGIC:
        message = _decode_binary(data)
    else:
        raise SchemaError("unknown payload encoding (neither JSON nor CLAE binary)")
    _check(message)
    return message


def state_message(robot: int, env: int, seq: int, t: float, values: Mapping[str, Any]) -> dict:
    """A ``state`` message; ``values`` holds the vectors, edits and collision flag as lists."""
    message = {"kind": "state", "robot": robot, "env": env, "seq": seq, "t": t}
    for name in (*VECTORS, *EDITS):
        message[name] = values.get(name, [])
    message["collision"] = bool(values.get("collision", False))
    return message


def episode_message(metrics: Mapping[str, Any], env: int = 0, episode: int = 0) -> dict:
    """An ``episode`` message: the metrics of one finished episode of one env."""
    return {"kind": "episode", "env": env, "episode": episode, "metrics": to_plain(metrics)}


def config_message(config: Mapping[str, Any]) -> dict:
    """A ``config`` message carrying the run configuration."""
    return {"kind": "config", "config": to_plain(config)}


def world_message(world: Mapping[str, Any] | Any, env: int = 0) -> dict:
    """A ``world`` message: room, obstacles, cameras and goals of one env.

    ``world`` is either a mapping for one env (``obstacles`` [O, 2] xy, ``obstacle_radius``,
    optional ``cameras`` [C, 4] rows ``(x, y, facing_x, facing_y)``, ``camera_radius``,
    ``goals`` [N, 3]) or an object with those attributes holding [E, ...] arrays (the
    simulator's ``World``), read at env ``env``.
    """
    if isinstance(world, Mapping):
        def get(name: str, default: Any = None) -> Any:
            return world.get(name, default)
    else:
        def get(name: str, default: Any = None) -> Any:
            value = getattr(world, name, default)
            return value[env] if hasattr(value, "shape") and len(value.shape) > 1 else value
    return to_plain({
        "kind": "world", "env": env, "room": get("room", ROOM),
        "obstacles": get("obstacles", []), "obstacle_radius": get("obstacle_radius", 0.3),
        "cameras": get("cameras") if get("cameras") is not None else [],
        "camera_radius": get("camera_radius", 2.5), "goals": get("goals", []),
    })


def to_plain(value: Any) -> Any:
    """``value`` with arrays, tensors, numpy scalars and paths turned into JSON types."""
    return json.loads(json.dumps(value, default=_plain_default))


def _plain_default(value: Any) -> Any:
    if hasattr(value, "detach"):
        value = value.detach().cpu()
    if hasattr(value, "tolist"):
        return value.tolist()
    return str(value)


@lru_cache(maxsize=64)
def _edits_struct(k: int) -> struct.Struct:
    return struct.Struct(f"<{k}f{k}f{k}i")


def _concatenate(parts: list[Any]) -> Any:
    """Side by side along the last axis: with torch if all parts are tensors, else numpy."""
    if all(hasattr(part, "detach") for part in parts):
        import torch  # only reached with tensors, so torch is imported already

        return torch.cat(parts, dim=1)
    return np.concatenate([_numpy(part) for part in parts], axis=1, dtype=np.float64)


def _numpy(value: Any) -> np.ndarray:
    if hasattr(value, "detach"):
        return value.detach().cpu().numpy()
    return np.asarray(value, dtype=np.float64)


@lru_cache(maxsize=64)
def _binary_state(k: int) -> struct.Struct:
    """Header, state fields and edits of one binary state payload, as a single struct."""
    return struct.Struct(_HEADER.format + _STATE.format[1:] + _edits_struct(k).format[1:])


@lru_cache(maxsize=64)
def _json_state(k: int, number: str) -> str:
    """The %-template of a JSON state payload with ``k`` edited latents."""
    def vector(length: int, fmt: str) -> str:
        return "[" + ",".join([fmt] * length) + "]"

    parts = [f'"v":{SCHEMA_VERSION}', '"enc":"json"', '"kind":"state"', '"robot":%d',
             '"env":%d', '"seq":%d', '"t":%r']
    lengths = {**VECTORS, "gains": k, "offsets": k}
    parts += [f'"{name}":{vector(lengths[name], number)}' for name in _FLOATS]
    parts += [f'"latents":{vector(k, "%d")}', '"collision":%s']
    return "{" + ",".join(parts) + "}"


def _number(x: float) -> str:
    """A JSON number as Python's json module writes non-finite ones (NaN, Infinity)."""
    if x != x:
        return "NaN"
    if x in (float("inf"), float("-inf")):
        return "Infinity" if x > 0 else "-Infinity"
    return f"{x:.7g}"


def _decode_json(data: bytes) -> dict:
    try:
        message = json.loads(data)
    except (UnicodeDecodeError, ValueError) as exc:
        raise SchemaError(f"malformed JSON payload: {exc}") from None
    if not isinstance(message, dict):
        raise SchemaError("JSON payload is not an object")
    if message.get("v") != SCHEMA_VERSION:
        raise SchemaError(f"unsupported schema version {message.get('v')!r}")
    if message.get("enc") != "json":
        raise SchemaError(f"JSON payload declares encoding {message.get('enc')!r}")
    return message


def _decode_binary(data: bytes) -> dict:
    if len(data) < _HEADER.size:
        raise SchemaError("truncated binary header")
    _, version, encoding, kind_id = _HEADER.unpack_from(data)
    if version != SCHEMA_VERSION:
        raise SchemaError(f"unsupported schema version {version}")
    if encoding != BINARY_ID or kind_id not in _KIND_NAMES:
        raise SchemaError(f"unknown binary encoding {encoding} or kind {kind_id}")
    kind = _KIND_NAMES[kind_id]
    message: dict[str, Any] = {"v": version, "enc": "binary", "kind": kind}
    body = memoryview(data)[_HEADER.size:]
    if kind != "state":
        try:
            rest = json.loads(bytes(body))
        except (UnicodeDecodeError, ValueError) as exc:
            raise SchemaError(f"malformed binary {kind} body: {exc}") from None
        if not isinstance(rest, dict):
            raise SchemaError(f"binary {kind} body is not an object")
        message.update(rest)
        return message
    try:
        robot, env, seq, t, collision, k, *vec = _STATE.unpack_from(body)
        edits = _edits_struct(k)
        if len(body) != _STATE.size + edits.size:
            raise SchemaError("binary state payload has the wrong length")
        values = edits.unpack_from(body, _STATE.size)
    except struct.error as exc:
        raise SchemaError(f"truncated binary state payload: {exc}") from None
    message.update(robot=robot, env=env, seq=seq, t=t, pos=vec[0:3], vel=vec[3:6],
                   goal=vec[6:9], thrusts=vec[9:13], gains=list(values[:k]),
                   offsets=list(values[k:2 * k]), latents=list(values[2 * k:]),
                   collision=collision)
    return message


def _check(message: dict) -> None:
    kind = message.get("kind")
    if kind not in KINDS:
        raise SchemaError(f"unknown message kind {kind!r}")
    if kind != "state":
        for name, kind_type in _REQUIRED[kind].items():
            if not isinstance(message.get(name), kind_type):
                raise SchemaError(f"{kind} message lacks a {name!r} {kind_type.__name__}")
        return
    for name in ("robot", "env", "seq"):
        if not isinstance(message.get(name), int):
            raise SchemaError(f"state message lacks an integer {name!r}")
    if not isinstance(message.get("t"), int | float):
        raise SchemaError("state message lacks a number 't'")
    for name, length in VECTORS.items():
        _check_numbers(message.get(name), name, length)
    k = len(message.get("latents") or [])
    for name in EDITS:
        _check_numbers(message.get(name), name, k)
    if not isinstance(message.get("collision"), bool):
        raise SchemaError("state message lacks a boolean 'collision'")


def _check_numbers(value: Any, name: str, length: int) -> None:
    if (type(value) is not list or len(value) != length
            or not all(type(x) in _NUMBER_TYPES for x in value)):
        raise SchemaError(f"state field {name!r} must be a list of {length} numbers")
