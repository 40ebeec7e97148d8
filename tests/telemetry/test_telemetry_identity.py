"""The edit in telemetry before the steering policy's first decision is the edit form's
identity (gain 1, offset 0), not zeros: in simulator streams (``SimTelemetry`` with an
``EditStream``) and in the hardware bridge (``TelemetryBridge``). Real zenoh sessions on
loopback, a real simulator, the bridge's real ``DroneState`` and app names."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch

from clae_sdk.edits import AffineEdit, MultiplicativeEdit
from clae_sdk.sim.core import Simulator
from clae_sdk.sim.rollout import rollout
from clae_sdk.telemetry import TelemetryPublisher, TelemetrySubscriber
from clae_sdk.telemetry.sim_stream import EditStream, SimTelemetry

LATENTS = [3, 7]


def _states(sub, count: int, timeout: float = 5.0) -> list[dict]:
    """State payloads in arrival order until ``count`` came (or none for ``timeout`` s)."""
    states = []
    for msg in sub.messages(timeout=timeout):
        if msg.kind == "state":
            states.append(msg.payload)
            if len(states) >= count:
                break
    return states


class DecidesLater:
    """A policy whose edit exists only from its ``first``-th call on (as a steering method
    holds ``None`` until it decides); thrusts: hover-ish zeros."""

    def __init__(self, first: int, decision: torch.Tensor):
        self.calls, self.first, self.decision = 0, first, decision
        self.held: torch.Tensor | None = None

    def __call__(self, obs: torch.Tensor) -> torch.Tensor:
        if self.calls == self.first:
            self.held = self.decision
        self.calls += 1
        return torch.zeros(*obs.shape[:-1], 4)


@pytest.mark.parametrize("form", [AffineEdit(), MultiplicativeEdit()], ids=lambda f: f.name)
def test_sim_stream_starts_at_the_identity_edit(pair, form) -> None:
    """A simulator episode streamed with the edit of a policy that decides at its 4th step:
    the first 3 records of every robot carry gains 1 and offsets 0 (the form's identity),
    the later ones the decision (affine: [m, c]; multiplicative: gains, offsets 0)."""
    sub_session, pub_session = pair
    n, steps = 4, 8
    sim = Simulator(1, n, "o_random", noise=False, seed=3, episode_seconds=steps / 100)
    k = len(LATENTS)
    decision = torch.tensor([2.0, 0.75, 0.05, -0.08][:form.num_params(k)]).expand(1, n, -1)
    policy = DecidesLater(3, decision)
    subscriber = TelemetrySubscriber(sub_session, run="identity")
    publisher = TelemetryPublisher(pub_session, "identity")
    try:
        assert publisher.wait_for_subscribers(10.0)
        stream = SimTelemetry(publisher, edit=EditStream(form, LATENTS, lambda: policy.held))
        rollout(sim, policy, telemetry=stream)
        states = _states(subscriber, steps * n)
    finally:
        publisher.close()
        subscriber.close()
    assert len(states) == steps * n
    for robot in range(n):
        mine = sorted((s for s in states if s["robot"] == robot), key=lambda s: s["seq"])
        assert [s["seq"] for s in mine] == list(range(steps))
        for s in mine[:3]:  # before the first decision
            assert s["gains"] == [1.0, 1.0] and s["offsets"] == [0.0, 0.0], s
            assert s["latents"] == LATENTS
        for s in mine[3:]:
            if form.name == "affine":
                assert s["gains"] == [2.0, 0.75] and s["offsets"] == [0.05, -0.08], s
            else:
                assert s["gains"] == [2.0, 0.75] and s["offsets"] == [0.0, 0.0], s


def test_edit_stream_takes_this_steps_params_and_refuses_other_forms() -> None:
    """Explicit params win over the source; a form without per-latent params is refused."""
    stream = EditStream(AffineEdit(), LATENTS)
    assert stream.fields(0, 2)["gains"].tolist() == [[1.0, 1.0]] * 2
    fields = stream.fields(1, 2, torch.arange(16.0).reshape(2, 2, 4))
    assert fields["gains"].tolist() == [[8.0, 9.0], [12.0, 13.0]]
    assert fields["offsets"].tolist() == [[10.0, 11.0], [14.0, 15.0]]
    fixed = EditStream(MultiplicativeEdit(), LATENTS, lambda: torch.tensor([3.0, 4.0]))
    assert fixed.fields(0, 2)["gains"].tolist() == [[3.0, 4.0]] * 2

    class NoParams:
        name = "none"

        def num_params(self, k):
            return 0

        def identity(self, k):
            return torch.zeros(0)

    with pytest.raises(ValueError, match="only k"):
        EditStream(NoParams(), LATENTS)


# ------------------------------------------------------------------ hardware bridge
def _bridge_setup(edit: str, latents=(3, 7, 11)):
    pytest.importorskip("clae_hw.bridge.telemetry")
    from clae_hw.bridge.bundle import BundleInfo
    from clae_hw.bridge.link import Drone
    from clae_hw.bridge.names import load_names
    from clae_hw.bridge.swarmfile import DroneSpec, SwarmSpec

    names = load_names()
    bundle = BundleInfo(path=Path("unused"), sha256="0" * 64, weights_hash=0,
                        behavior="velocity", edit=edit, latents=tuple(latents))
    spec = SwarmSpec(behavior="velocity", bundle=Path("unused"),
                     drones=tuple(DroneSpec(i, f"udp://127.0.0.1:{19850 + i}",
                                            (0.5 * i, 2.0, 1.0)) for i in range(2)))
    drones = [Drone(i, spec.drones[i].uri, scf=None) for i in range(2)]
    return names, bundle, spec, drones


def _estimate(drone, step: int, names) -> None:
    """One state-estimate packet (and the control block's forces) of ``drone``."""
    from clae_hw.bridge.names import STATE

    drone.state.update("state", step, dict(zip(STATE[:6], [0.1 * drone.index, 0.0, 1.0,
                                                            0.0, 0.0, 0.0], strict=True)))
    drone.state.update("control", step, {f: 0.3 for f in names.forces[:4]})


def test_bridge_reports_the_identity_before_the_first_decision(pair) -> None:
    """Through a real publisher and subscriber: before any edit log arrived, and while the
    app logs all-zero edit params (its state before the first decision), every drone's
    record carries gains 1 and offsets 0; then the logged decision; a drone with steering
    off (CLAE_FLAG_STEER_OFF) is back at the identity; a non-finite logged gain reads 1."""
    from clae_hw.bridge.telemetry import TelemetryBridge

    names, bundle, spec, drones = _bridge_setup("affine")
    gain_slots, offset_slots = bundle.edit_layout(len(names.edit_params))
    gain_names = [names.edit_params[i] for i in gain_slots]
    offset_names = [names.edit_params[i] for i in offset_slots]
    everything = [*gain_names, *offset_names]
    sub_session, pub_session = pair
    subscriber = TelemetrySubscriber(sub_session, run="hwidentity")
    publisher = TelemetryPublisher(pub_session, "hwidentity")
    records: list[list[dict]] = []
    try:
        assert publisher.wait_for_subscribers(10.0)
        bridge = TelemetryBridge(publisher, drones, spec, names, bundle)
        bridge.start()

        def publish(step: int) -> list[dict]:
            for d in drones:
                _estimate(d, step, names)
            assert bridge.publish()
            got = sorted(_states(subscriber, len(drones)), key=lambda s: s["robot"])
            records.append(got)
            return got

        publish(1)  # no edit log yet
        for d in drones:  # the app's edit params before its first decision: zeros
            d.state.update("edit", 2, dict.fromkeys(everything, 0.0))
        publish(2)
        decided = dict(zip(everything, [2.0, 0.6, 1.5, 0.05, -0.02, 0.0], strict=True))
        for d in drones:
            d.state.update("edit", 3, decided)
        drones[1].state.update("control", 3, {names.flags: 0x0080})  # steering off
        publish(3)
        drones[0].state.update("edit", 4, decided | {gain_names[1]: math.nan})
        publish(4)
    finally:
        publisher.close()
        subscriber.close()
    for step in records[:2]:
        for s in step:
            assert s["gains"] == [1.0, 1.0, 1.0] and s["offsets"] == [0.0, 0.0, 0.0], s
            assert s["latents"] == [3, 7, 11]
    first, off = records[2]
    assert first["gains"] == [2.0, 0.6, 1.5] and first["offsets"] == [0.05, -0.02, 0.0]
    assert off["gains"] == [1.0, 1.0, 1.0] and off["offsets"] == [0.0, 0.0, 0.0]
    assert records[3][0]["gains"] == [2.0, 1.0, 1.5]


def test_bridge_multiplicative_identity_is_gain_1_offset_0() -> None:
    """For a multiplicative bundle the identity of the logged slots is gain 1 (and the
    records' offsets 0), read from the SDK's edit form."""
    from clae_hw.bridge.telemetry import edit_identity

    names, bundle, _, _ = _bridge_setup("multiplicative")
    identity = edit_identity(bundle, len(names.edit_params))
    assert identity == [1.0, 1.0, 1.0]
    names, affine, _, _ = _bridge_setup("affine")
    assert edit_identity(affine, 32) == [1.0, 1.0, 1.0, 0.0, 0.0, 0.0]
    assert np.allclose(AffineEdit().identity(3).numpy(), [1, 1, 1, 0, 0, 0])
