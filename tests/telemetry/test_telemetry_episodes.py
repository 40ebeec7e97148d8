"""Episode-running commands publish into telemetry: ``clae sim run`` and ``clae eval``."""

from __future__ import annotations

import time

from clae_sdk.cli import main
from clae_sdk.telemetry import TelemetrySubscriber


def _drain(sub, quiet: float = 1.0):
    messages, last = [], time.monotonic()
    while time.monotonic() - last < quiet:
        msg = sub.recv(timeout=0.1)
        if msg is not None:
            messages.append(msg)
            last = time.monotonic()
    return messages


def test_sim_run_streams_world_every_step_and_episode(listener, tmp_path):
    session, endpoint = listener
    sub = TelemetrySubscriber(session, run="simrun")
    code = main(["sim", "run", "--policy", "hover", "--seconds", "0.5", "--out", str(tmp_path),
                 "--telemetry", "--run", "simrun", "--connect", endpoint, "--no-scouting"])
    assert code == 0
    messages = _drain(sub)
    kinds = [m.kind for m in messages]
    assert kinds.count("world") == 1 and kinds.count("episode") == 1
    states = [m for m in messages if m.kind == "state"]
    assert len(states) == 50 * 8  # 0.5 s at 100 Hz, 8 robots
    per_robot = {}
    for m in states:
        per_robot.setdefault(m.robot, []).append(m.payload["seq"])
    assert all(seqs == list(range(50)) for seqs in per_robot.values())
    hover_u = 1 / 1.9
    assert all(abs(u - hover_u) < 1e-4 for u in states[0].payload["thrusts"])
    world = next(m for m in messages if m.kind == "world").payload
    assert len(world["obstacles"]) == 12 and len(world["goals"]) == 8


def test_eval_streams_into_the_same_keys(listener):
    session, endpoint = listener
    sub = TelemetrySubscriber(session, run="evalrun")
    code = main(["eval", "--policy", "hover", "--episodes", "2", "--batch", "2", "--json",
                 "--telemetry", "--run", "evalrun", "--connect", endpoint, "--no-scouting",
                 "--telemetry-encoding", "binary"])
    assert code == 0
    messages = _drain(sub)
    assert sum(m.kind == "state" for m in messages) == 1500 * 8
    episode = next(m for m in messages if m.kind == "episode").payload
    assert episode["metrics"]["success_rate"] == 0.0


def test_eval_of_a_steering_method_streams_its_held_edit(listener):
    """``clae eval --method clae --telemetry``: the states carry the edit the steering
    policy holds (its first decision comes before the first step), the same gains and
    offsets for the action_repeat = 5 steps of a decision, new ones at the next."""
    session, endpoint = listener
    sub = TelemetrySubscriber(session, run="evalclae")
    code = main(["eval", "--behavior", "velocity", "--method", "clae", "--episodes", "1",
                 "--batch", "1", "--seconds", "0.2", "--json", "--telemetry", "--run",
                 "evalclae", "--connect", endpoint, "--no-scouting"])
    assert code == 0
    states = [m for m in _drain(sub) if m.kind == "state" and m.robot == 0]
    assert 0 < len(states) <= 20  # a loaded machine may drop some (counted, never waited)
    assert all(len(m.payload["latents"]) == len(m.payload["gains"]) == 32 for m in states)
    edits: dict[int, set] = {}  # decision (5 steps each) -> the edits its steps carried
    for m in states:
        edit = (tuple(m.payload["gains"]), tuple(m.payload["offsets"]))
        edits.setdefault(m.payload["seq"] // 5, set()).add(edit)
    assert all(len(held) == 1 for held in edits.values())  # held for its 5 steps
    assert all(held != {((1.0,) * 32, (0.0,) * 32)} for held in edits.values())  # decided
    firsts = [next(iter(held)) for _, held in sorted(edits.items())]
    assert len(firsts) < 2 or len(set(firsts)) > 1  # the next decision is another edit
