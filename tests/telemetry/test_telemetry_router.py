"""``clae telemetry router``: a zenoh router in a subprocess on a free loopback port links a
simulator run's telemetry publisher (the SDK's, as ``clae sim run`` builds it) with a plain
zenoh client subscriber (no SDK classes) and an SDK subscriber in client mode; the records
decode with the SDK's schema and are the run's. Scouting off, explicit endpoints."""

from __future__ import annotations

import json
import signal
import time

import torch
import zenoh
from telemetry_helpers import CLI, Proc

from clae_sdk.sim.core import Simulator
from clae_sdk.sim.rollout import rollout
from clae_sdk.telemetry import (
    TelemetryOptions,
    TelemetrySubscriber,
    ZenohOptions,
    build_publisher,
    decode,
)
from clae_sdk.telemetry.sim_stream import SimTelemetry

RUN = "routed"
DRONES, STEPS = 4, 30


def _client(endpoint: str) -> zenoh.Session:
    """A plain zenoh client session connected to the router, nothing else."""
    config = zenoh.Config()
    config.insert_json5("mode", json.dumps("client"))
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    return zenoh.open(config)


def _drain(channel, quiet: float = 2.0, limit: float = 60.0) -> list:
    """Samples from a FIFO subscriber until none came for ``quiet`` s."""
    samples, last, start = [], time.monotonic(), time.monotonic()
    while time.monotonic() - last < quiet and time.monotonic() - start < limit:
        sample = channel.try_recv()
        if sample is None:
            time.sleep(0.01)
            continue
        samples.append(sample)
        last = time.monotonic()
    return samples


def test_router_links_a_sim_runs_publisher_with_a_plain_zenoh_client() -> None:
    router = Proc([*CLI, "router", "--listen", "tcp/127.0.0.1:0", "--no-scouting"])
    endpoint = router.endpoint()
    router.wait_for(r"zenoh router \S+ running")
    client = _client(endpoint)
    sdk_sub = None
    try:
        assert client.info.routers_zid(), "the client found no router"
        channel = client.declare_subscriber(f"clae/{RUN}/**", zenoh.handlers.FifoChannel(10_000))
        sdk_sub = TelemetrySubscriber.open(ZenohOptions(connect=[endpoint], scouting=False,
                                                         mode="client"), run=RUN)
        options = TelemetryOptions(enabled=True, run=RUN,
                                   zenoh=ZenohOptions(connect=[endpoint], scouting=False))
        publisher = build_publisher(options, config={"command": "sim run", "seed": 5})
        try:
            assert publisher.wait_for_subscribers(15.0, settle=0.3)
            sim = Simulator(1, DRONES, "o_random", noise=False, seed=5,
                            episode_seconds=STEPS / 100)
            rollout(sim, lambda obs: torch.zeros(*obs.shape[:-1], 4),
                    telemetry=SimTelemetry(publisher))
            final = sim.state.pos[0].tolist()
            # the retained config, asked through the router by the plain client
            configs = [decode(r.ok.payload.to_bytes()) for r in
                       client.get(f"clae/{RUN}/config", timeout=5.0) if r.ok is not None]
        finally:
            publisher.close()
        samples = _drain(channel)
        sdk_states = sum(m.kind == "state" for m in sdk_sub.messages(timeout=2.0))
    finally:
        if sdk_sub is not None:
            sdk_sub.close()
        client.close()
        router.popen.send_signal(signal.SIGINT)  # Ctrl-C
        code, _ = router.finish(30.0)
    assert code == 0 and "zenoh router stopped" in "".join(router.stderr), router.stderr

    assert configs and configs[0]["config"] == {"command": "sim run", "seed": 5}
    messages = [(str(s.key_expr), decode(s.payload.to_bytes())) for s in samples]
    assert all(key.startswith(f"clae/{RUN}/") for key, _ in messages)
    kinds = [m["kind"] for _, m in messages]
    assert kinds.count("world") == 1 and kinds.count("episode") == 1
    states = [(key, m) for key, m in messages if m["kind"] == "state"]
    assert len(states) == STEPS * DRONES
    for robot in range(DRONES):
        mine = [m for key, m in states if key == f"clae/{RUN}/cf{robot}/state"]
        assert [m["seq"] for m in mine] == list(range(STEPS))
        assert all(m["robot"] == robot and m["env"] == 0 for m in mine)
        assert abs(mine[-1]["t"] - STEPS / 100) < 1e-4
        assert all(abs(a - b) < 1e-5 for a, b in zip(mine[-1]["pos"], final[robot],
                                                      strict=True))
    world = next(m for _, m in messages if m["kind"] == "world")
    assert len(world["goals"]) == DRONES
    assert sdk_states == STEPS * DRONES  # the SDK's subscriber, a client of the same router


def test_router_prints_its_endpoints_and_watch_joins_it_as_a_client() -> None:
    """The router prints the endpoint it listens on; 'clae telemetry watch --zenoh-mode
    client --connect' joins it and sees a peer publisher's robots; Ctrl-C stops the router
    with a message and exit code 0."""
    from telemetry_helpers import drones

    from clae_sdk.telemetry import TelemetryPublisher

    router = Proc([*CLI, "router", "--listen", "tcp/127.0.0.1:0", "--no-scouting"])
    endpoint = router.endpoint()
    assert not endpoint.endswith(":0")
    publisher = TelemetryPublisher.open(ZenohOptions(connect=[endpoint], scouting=False),
                                        run="watched")
    watch = Proc([*CLI, "watch", "--json", "--duration", "6", "--run", "watched",
                  "--zenoh-mode", "client", "--connect", endpoint, "--no-scouting"])
    try:
        watch.wait_for(r"zenoh: connecting to " + endpoint.replace(".", r"\."))
        assert publisher.wait_for_subscribers(15.0, settle=0.3)
        step = 0
        while watch.popen.poll() is None and step < 2000:
            publisher.publish_step(step * 0.01, drones(step, 2))
            step += 1
            time.sleep(0.01)
        code, out = watch.finish(30.0)
    finally:
        publisher.close()
        router.popen.send_signal(signal.SIGINT)
        router_code, _ = router.finish(30.0)
    assert code == 0, watch.stderr
    view = json.loads(out.strip().splitlines()[-1])
    assert sorted(r["robot"] for r in view["robots"]) == [0, 1]
    assert router_code == 0 and "zenoh router stopped" in "".join(router.stderr)
