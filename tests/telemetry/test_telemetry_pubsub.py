"""Publisher and subscriber over real zenoh sessions on loopback, in one process."""

import threading
import time

import numpy as np
import pytest
from telemetry_helpers import (
    ROBOTS,
    assert_complete_in_order,
    collect_states,
    drones,
    publish_stream,
    states_by_robot,
)

from clae_sdk.telemetry import TelemetryPublisher, TelemetrySubscriber
from clae_sdk.telemetry.schema import encode, state_message


def _linked(a, b, run="r1", **kwargs):
    sub = TelemetrySubscriber(a, "*")
    pub = TelemetryPublisher(b, run, **kwargs)
    assert pub.wait_for_subscribers(5.0)
    return sub, pub


@pytest.mark.parametrize("encoding", ["json", "binary"])
def test_8000_messages_as_fast_as_possible_arrive_complete_and_in_order(pair, encoding):
    sub, pub = _linked(*pair, encoding=encoding)
    start = time.perf_counter()
    publish_stream(pub, 1000)  # 8 robots x 100 Hz x 10 s of sim time
    loop_seconds = time.perf_counter() - start
    pub.close()
    assert pub.stats.dropped == 0 and pub.stats.published == 8000
    got = states_by_robot(collect_states(sub, 8000))
    sub.close()
    assert_complete_in_order(got, 1000)
    assert sub.stats.invalid == 0
    assert loop_seconds < 5.0


def test_real_rate_stream_for_two_seconds_arrives_in_order_and_on_time(pair):
    sub, pub = _linked(*pair)
    arrivals = []
    sub.on_state(lambda msg: arrivals.append(msg.received))
    publish_stream(pub, 200, rate_hz=100)  # 2 s at 100 Hz, 8 robots
    pub.close()
    got = states_by_robot(collect_states(sub, 1600))
    sub.close()
    assert_complete_in_order(got, 200)
    assert 1.7 < arrivals[-1] - arrivals[0] < 3.0  # paced, not bunched at the end


def test_malformed_and_wrong_version_payloads_are_counted_and_skipped(pair):
    a, b = pair
    sub, pub = _linked(a, b)
    good = state_message(0, 0, 0, 0.0, {k: v[0].tolist() for k, v in drones(0).items()
                                        if k != "latents"} | {"latents": [3, 7, 11]})
    bad = [b"garbage", b"{\"v\": 99}", encode(good, "json").replace(b'"v":1', b'"v":2'),
           b"CLAE\x07\x01\x01", b"", encode(good, "binary")[:-1]]
    publisher = b.declare_publisher("clae/r1/cf0/state")
    time.sleep(0.1)
    for i, payload in enumerate(bad):
        publisher.put(payload)
        publisher.put(encode({**good, "seq": i}, "json"))
    publisher.undeclare()
    got = [m for m in collect_states(sub, len(bad)) if m.kind == "state"]
    pub.close()
    sub.close()
    assert [m.payload["seq"] for m in got] == list(range(len(bad)))
    assert sub.stats.invalid == len(bad) and sub.stats.last_invalid


def test_callbacks_iterator_liveliness_and_episode_metrics(pair):
    sub, pub = _linked(*pair)
    states, episodes = [], []
    sub.on_state(states.append)
    sub.on_episode(episodes.append)
    sub.on_state(lambda msg: 1 / 0)  # a failing callback is logged, the others go on
    publish_stream(pub, 5)
    pub.publish_episode({"sr": 0.5, "cf": np.float64(0.25)})
    pub.close()
    kinds = [m.kind for m in sub.messages(timeout=0.5)]
    sub.close()
    assert len(states) == 5 * ROBOTS and sub.stats.callback_errors == 5 * ROBOTS
    assert episodes[0].payload["metrics"] == {"sr": 0.5, "cf": 0.25}
    assert episodes[0].key == "clae/r1/episode" and episodes[0].run == "r1"
    assert kinds.count("alive") == 2 * ROBOTS  # one token per robot, withdrawn on close


def test_config_and_world_are_answered_to_late_subscribers(pair):
    a, b = pair
    pub = TelemetryPublisher(b, "late", config={"behavior": "stealth", "robots": 8})
    pub.publish_world({"obstacles": [[0.0, 0.0]], "cameras": [[1.0, 2.0, 0.0, 1.0]]}, env=0)
    pub.publish_world({"obstacles": [[1.0, 1.0], [2.0, 2.0]]}, env=1)
    time.sleep(0.3)
    sub = TelemetrySubscriber(a, "late")
    assert sub.fetch_retained() == 3
    got = list(sub.messages(timeout=0.2))
    pub.close()
    sub.close()
    worlds = sorted((m.payload["env"], len(m.payload["obstacles"])) for m in got
                    if m.kind == "world")
    assert worlds == [(0, 1), (1, 2)]
    assert [m.payload["config"] for m in got if m.kind == "config"] == [
        {"behavior": "stealth", "robots": 8}]


def test_rate_limit_caps_steps_per_wall_second(pair):
    """At 20 Hz: steps that pass are at least 50 ms of wall time apart, and at most 20 a
    second pass, however fast (or, on a loaded machine, slowly) the loop runs; the others
    are counted as decimated, and every one that passed arrives."""
    sub, pub = _linked(*pair, rate_hz=20)
    passed_at = []
    start = time.monotonic()
    for step in range(100):  # paced at about 100 steps/s
        wait = start + step / 100 - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        decimated = pub.stats.decimated
        pub.publish_step(step * 0.01, drones(step))
        if pub.stats.decimated == decimated:
            passed_at.append(time.monotonic())
    elapsed = time.monotonic() - start
    pub.close()
    got = states_by_robot(sub.messages(timeout=3.0))  # a loaded machine delivers late
    sub.close()
    steps = [p["t"] for p in got["cf0"]]
    assert pub.stats.decimated == 100 - len(passed_at)
    assert 5 <= len(passed_at) <= elapsed * 20 + 1
    assert all(b - a >= 0.05 - 1e-3 for a, b in zip(passed_at, passed_at[1:], strict=False))
    # every step that passed arrived, but for any the full send queue dropped (counted)
    assert len(steps) == len(passed_at) - pub.stats.dropped // ROBOTS


def test_a_stuck_subscriber_makes_the_publisher_drop_never_block(pair):
    a, b = pair
    sub = TelemetrySubscriber(a, "*", queue_size=0)
    gate = threading.Event()
    sub.on_state(lambda msg: gate.wait())  # congests zenoh, then TCP, then the publisher
    pub = TelemetryPublisher(b, "busy")
    assert pub.wait_for_subscribers(5.0)
    steps = [drones(i) for i in range(100)]
    longest = 0.0
    for i in range(20_000):
        before = time.perf_counter()
        pub.publish_step(i * 0.01, steps[i % 100])
        longest = max(longest, time.perf_counter() - before)
    gate.set()
    pub.close()
    sub.close()
    assert pub.stats.dropped > 0 and pub.stats.published + pub.stats.dropped == 160_000
    # no call waited for the stuck subscriber (~20 us a step idle; a blocked publish would
    # hang for as long as the gate is shut); 1 s leaves room for a loaded machine
    assert longest < 1.0


def test_publish_step_checks_shapes(listener):
    session, _ = listener
    with TelemetryPublisher(session, "shapes") as pub:
        step = drones(0)
        with pytest.raises(ValueError, match="needs vel"):
            pub.publish_step(0.0, {"pos": step["pos"]})
        with pytest.raises(ValueError, match="goal must have shape"):
            pub.publish_step(0.0, step | {"goal": np.zeros((3, 3))})
        with pytest.raises(ValueError, match="given together"):
            pub.publish_step(0.0, {k: v for k, v in step.items() if k != "gains"})
        with pytest.raises(ValueError, match="unknown fields"):
            pub.publish_step(0.0, step | {"yaw": np.zeros(8)})
        assert pub.publish_step(0.0, {k: step[k] for k in ("pos", "vel", "goal", "thrusts")})
