import json
import struct

import numpy as np
import pytest

from clae_sdk.telemetry.schema import (
    MAGIC,
    SCHEMA_VERSION,
    SchemaError,
    config_message,
    decode,
    encode,
    encode_states,
    episode_message,
    state_message,
    world_message,
)

STATE = state_message(3, 1, 42, 0.25, {
    "pos": [1.0, -2.0, 1.5], "vel": [0.5, 0.0, -0.25], "goal": [4.0, 4.0, 2.0],
    "thrusts": [0.1, 0.2, 0.3, 0.4], "gains": [1.5, 2.0], "offsets": [0.05, -0.1],
    "latents": [4, 17], "collision": True})
OTHERS = [episode_message({"sr": 0.75, "cf": np.float32(0.5)}, env=1, episode=2),
          config_message({"behavior": "velocity", "seed": np.int64(3), "k": [1, 2]}),
          world_message({"obstacles": np.array([[0.0, 1.0], [2.0, -3.0]]),
                         "cameras": [[1.0, 1.0, 0.0, 1.0]]}, env=0)]


@pytest.mark.parametrize("encoding", ["json", "binary"])
def test_every_kind_round_trips_and_reencodes_to_the_same_bytes(encoding):
    for message in [STATE, *OTHERS]:
        data = encode(message, encoding)
        decoded = decode(data)
        assert decoded["v"] == SCHEMA_VERSION and decoded["enc"] == encoding
        if encoding == "json" or message is not STATE:  # binary states are float32
            assert {k: v for k, v in decoded.items() if k not in ("v", "enc")} == message
        assert encode(decoded, decoded["enc"]) == data  # what replay relies on


def test_binary_state_is_compact_and_float32_exact_enough():
    data = encode(STATE, "binary")
    assert data[:4] == MAGIC and len(data) < len(encode(STATE, "json")) / 2
    decoded = decode(data)
    for name in ("pos", "vel", "goal", "thrusts", "gains", "offsets"):
        assert decoded[name] == pytest.approx(STATE[name], abs=1e-6)
    assert decoded["latents"] == [4, 17] and decoded["collision"] is True
    assert (decoded["robot"], decoded["env"], decoded["seq"], decoded["t"]) == (3, 1, 42, 0.25)


def test_json_payload_is_the_documented_flat_object():
    payload = json.loads(encode(STATE, "json"))
    assert list(payload)[:3] == ["v", "enc", "kind"]
    assert payload["kind"] == "state" and payload["latents"] == [4, 17]


def test_world_message_reads_the_simulator_world_shape():
    class World:  # the attribute layout of clae_sdk.sim.world.World ([E, ...] arrays)
        obstacles = np.zeros((2, 5, 2))
        obstacle_radius = 0.3
        cameras = np.ones((2, 3, 4))
        camera_radius = 2.5
        goals = np.zeros((2, 8, 3))

    message = world_message(World(), env=1)
    assert len(message["obstacles"]) == 5 and len(message["cameras"]) == 3
    assert len(message["goals"]) == 8 and message["room"][0] == [-5.0, 5.0]


def _json(**changes):
    payload = json.loads(encode(STATE, "json"))
    payload.update(changes)
    return json.dumps(payload).encode()


@pytest.mark.parametrize("data", [
    b"", b"hello", b"\xff\xfe\x00", b"{not json", b"[1, 2]", b"{}",
    _json(v=2), _json(v="1"), _json(enc="binary"), _json(kind="pose"),
    _json(pos=[1, 2]), _json(pos=["a", 1, 2]), _json(seq=None), _json(collision="yes"),
    _json(gains=[1.0]), json.dumps({"v": 1, "enc": "json", "kind": "episode"}).encode(),
    struct.pack("<4sBBB", MAGIC, 2, 1, 1) + encode(STATE, "binary")[7:],   # other version
    struct.pack("<4sBBB", MAGIC, 1, 9, 1) + encode(STATE, "binary")[7:],   # other encoding
    struct.pack("<4sBBB", MAGIC, 1, 1, 9),                                 # other kind
    encode(STATE, "binary")[:-3], encode(STATE, "binary") + b"\x00", MAGIC + b"\x01",
    struct.pack("<4sBBB", MAGIC, 1, 1, 2) + b"\xff\x00",
])
def test_decode_rejects_what_it_cannot_trust(data):
    with pytest.raises(SchemaError):
        decode(data)


def test_encode_refuses_an_unknown_encoding():
    with pytest.raises(ValueError, match="unknown telemetry encoding"):
        encode(STATE, "msgpack")


@pytest.mark.parametrize("encoding", ["json", "binary"])
def test_encoding_a_whole_step_equals_encoding_each_robot(encoding):
    rng = np.random.default_rng(0)
    values = {"pos": rng.normal(size=(4, 3)), "vel": rng.normal(size=(4, 3)),
              "goal": rng.normal(size=(4, 3)), "thrusts": rng.random((4, 4)),
              "gains": rng.random((4, 2)) + 1, "offsets": rng.random((4, 2)) / 10,
              "latents": np.array([2, 9]), "collision": np.array([True, False, False, True])}
    batch = encode_states(0.5, 2, range(4), [7, 7, 7, 7], values, encoding)
    for robot, payload in enumerate(batch):
        one = decode(payload)
        assert (one["robot"], one["env"], one["seq"], one["t"]) == (robot, 2, 7, 0.5)
        assert encode(one, encoding) == payload
        assert one["pos"] == pytest.approx(values["pos"][robot].tolist(), rel=1e-6)


def test_non_finite_numbers_still_make_a_valid_json_payload():
    message = {**STATE, "pos": [float("nan"), float("inf"), 1.0]}
    decoded = decode(encode(message, "json"))
    assert np.isnan(decoded["pos"][0]) and decoded["pos"][1] == float("inf")
