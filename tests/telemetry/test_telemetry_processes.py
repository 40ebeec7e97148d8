"""Telemetry across processes: real zenoh peers on loopback, subprocesses with timeouts."""

import json
import os
import signal
import sys
import time

from telemetry_helpers import (
    CLI,
    HERE,
    ROBOTS,
    Proc,
    assert_complete_in_order,
    collect_states,
    publish_stream,
    states_by_robot,
)

from clae_sdk.telemetry import (
    TelemetryPublisher,
    TelemetryRecorder,
    TelemetrySubscriber,
    loopback_options,
    read_recording,
)

SCRIPT = [sys.executable, str(HERE / "telemetry_processes.py")]


def _publisher(endpoint, run="x", **kwargs):
    pub = TelemetryPublisher.open(loopback_options(connect=[endpoint]), run, **kwargs)
    assert pub.wait_for_subscribers(10.0)
    return pub


def test_subscriber_process_gets_8000_in_order_and_exits_without_closing():
    proc = Proc([*SCRIPT, "subscribe", "8000"])
    with _publisher(proc.endpoint()) as pub:
        publish_stream(pub, 1000)
    code, out = proc.finish(timeout=20)
    assert code == 0, proc.stderr
    result = json.loads(out)
    assert result["callbacks"] == 8000 and result["invalid"] == 0
    assert sorted(result["seqs"]) == sorted(f"clae/x/cf{i}/state" for i in range(ROBOTS))
    assert all(seqs == list(range(1000)) for seqs in result["seqs"].values())


def test_publisher_process_to_subscriber_here(listener):
    session, endpoint = listener
    sub = TelemetrySubscriber(session)
    proc = Proc([*SCRIPT, "publish", endpoint, "1000", "binary"])
    got = states_by_robot(collect_states(sub, 8000, timeout=10.0))
    code, out = proc.finish(timeout=20)
    sub.close()
    assert code == 0, proc.stderr
    assert json.loads(out) == {"published": 8000, "dropped": 0}
    assert_complete_in_order(got, 1000)


def test_cli_recorder_process_records_everything_and_stops_after_duration(tmp_path):
    out = tmp_path / "run.jsonl"
    proc = Proc([*CLI, "record", "--out", str(out), "--listen", "tcp/127.0.0.1:0",
                 "--no-scouting", "--duration", "2"])
    with _publisher(proc.endpoint(), encoding="binary", config={"seed": 1}) as pub:
        publish_stream(pub, 1000)
        pub.publish_episode({"sr": 1.0})
    code, _ = proc.finish(timeout=15)
    assert code == 0, proc.stderr
    messages = list(read_recording(out))
    assert_complete_in_order(states_by_robot(messages), 1000)
    assert [m.kind for m in messages if m.kind != "state"] == ["config", "episode"]
    assert messages[0].payload["enc"] == "binary"


def test_recorder_killed_with_sigkill_leaves_a_readable_file(tmp_path):
    out = tmp_path / "killed.jsonl"
    proc = Proc([*CLI, "record", "--out", str(out), "--listen", "tcp/127.0.0.1:0",
                 "--no-scouting"])
    pub = _publisher(proc.endpoint())
    publish_stream(pub, 150, rate_hz=100)  # 1.5 s at 100 Hz, still streaming when killed
    os.kill(proc.popen.pid, signal.SIGKILL)
    proc.finish(timeout=10)
    publish_stream(pub, 10)  # the recorder is gone; the run goes on
    pub.close()
    lines = out.read_bytes().split(b"\n")
    complete = lines[:-1]  # lines[-1] is b"" or the one partial line
    for line in complete:
        json.loads(line)
    messages = list(read_recording(out))
    assert len(messages) == len(complete)
    by_robot = states_by_robot(messages)
    for robot in range(ROBOTS):  # everything older than the last second is there
        assert set(range(50)) <= {p["seq"] for p in by_robot[f"cf{robot}"]}


# The replay test's stream: 25 steps / s of 8 robots is 200 messages / s, 400 in the 2x
# replay, a pace a replayer keeps on a loaded 2-core machine (at 100 steps / s it once fell
# behind, to a 1x pace: slope 1.03).
REPLAY_STEPS, REPLAY_RATE = 50, 25


def test_replay_reproduces_keys_payloads_order_and_timing(tmp_path, listener):
    session, endpoint = listener
    recorded = tmp_path / "recorded.jsonl"
    with TelemetryRecorder(recorded) as recorder:
        sub = TelemetrySubscriber(session, queue_size=0)
        sub.on_message(recorder.write)
        with _publisher(endpoint, run="orig", config={"k": 1}) as pub:
            pub.publish_world({"obstacles": [[0.0, 0.0]]})
            publish_stream(pub, REPLAY_STEPS, rate_hz=REPLAY_RATE)  # 2 s
            pub.publish_episode({"sr": 0.5})
        time.sleep(0.3)
        sub.close()
    original = list(read_recording(recorded))
    assert len(original) == REPLAY_STEPS * ROBOTS + 3

    sub = TelemetrySubscriber(session)
    replayer = Proc([*CLI, "replay", str(recorded), "--speed", "2", "--delay", "0.3",
                     "--connect", endpoint, "--no-scouting"])
    replayed = collect_states(sub, REPLAY_STEPS * ROBOTS, timeout=10.0)
    replayed += list(sub.messages(timeout=0.3))
    assert replayer.finish(timeout=15)[0] == 0, replayer.stderr
    sub.close()
    assert [m.key for m in replayed] == [m.key for m in original]
    assert [m.payload for m in replayed] == [m.payload for m in original]
    # At 2x speed robot 0's replayed times are its recorded ones at half the pace: the
    # least-squares slope of replayed against recorded receive times is 0.5 (1.0 at 1x, 0
    # when sent in one burst). A fit over 50 steps is robust to jitter on both sides and to
    # a passing stall that a loaded machine puts between a few of them.
    def robot0_times(messages):
        return [m.received for m in messages if m.key.endswith("cf0/state")]

    recorded_t, replayed_t = robot0_times(original), robot0_times(replayed)
    assert len(recorded_t) == len(replayed_t) == REPLAY_STEPS
    mean_o, mean_r = sum(recorded_t) / REPLAY_STEPS, sum(replayed_t) / REPLAY_STEPS
    slope = (sum((o - mean_o) * (r - mean_r) for o, r in zip(recorded_t, replayed_t, strict=True))
             / sum((o - mean_o) ** 2 for o in recorded_t))
    assert 0.4 < slope < 0.6, slope
    total_replayed = replayed[-1].received - replayed[0].received
    total_original = original[-1].received - original[0].received
    assert total_replayed < 0.8 * total_original  # a 1x replay would take as long
