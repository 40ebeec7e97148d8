"""``clae hw deploy`` against the software swarm: real cflib over UDP, every call bounded."""

from __future__ import annotations

import threading

import pytest
from bridge_helpers import MULTIPLICATIVE, soft_swarm, spec_for
from clae_hw.bridge.bundle import load_bundle_info
from clae_hw.bridge.deploy import DeployPlan, deploy, verify
from clae_hw.bridge.errors import BridgeError, DeployRefused
from clae_hw.bridge.link import SwarmLink
from clae_hw.commands import Arm
from hw_helpers import watchdog


def test_deploy_to_8_drones_confirms_every_param_on_the_models(bridge, velocity_bundle,
                                                                app_names) -> None:
    """Every param the plan writes holds on every model (goals, groups, side, behavior id
    from the C constants, out-of-tree controller, CLAE off), the obstacle and camera lists
    arrived as uploaded, each drone was armed, and ``verify`` then passes."""
    drones, link = bridge(8, velocity_bundle.weights_hash)
    spec = spec_for(drones.uris)
    plan = DeployPlan(spec, velocity_bundle, app_names)
    reports = watchdog(lambda: deploy(link, plan, log=lambda _: None), 30.0, what="deploy")
    assert len(reports) == 8
    for server, drone in zip(drones, link.drones, strict=True):
        model = server.model
        wanted = dict(plan.writes(spec.drones[drone.index]))
        assert wanted["clae.goalX"] == 0.5 * drone.index and wanted["clae.group"] == \
            drone.index // 4
        for name, value in wanted.items():
            assert model.get_param(name) == pytest.approx(value, abs=1e-6), name
        assert model.get_param("clae.behavior") == 1 and model.get_param("clae.enable") == 0
        assert model.get_param("stabilizer.controller") == 6
        assert model.obstacles == [tuple(map(float, o)) for o in spec.obstacles]
        assert model.cameras == [tuple(map(float, c)) for c in spec.cameras]
        assert server.armed and Arm(arm=True) in model.commands
    watchdog(lambda: verify(link, plan), 20.0, what="verify")


def test_deploy_survives_20_percent_loss(bridge, velocity_bundle, app_names) -> None:
    """With 20 % of packets dropped both ways after connecting, every write is still
    confirmed (requests are resent, cflib's param queue is not used) and read back."""
    drones, link = bridge(4, velocity_bundle.weights_hash, seed=5)
    for server in drones:
        server.faults.set_loss(0.2)
    plan = DeployPlan(spec_for(drones.uris), velocity_bundle, app_names)
    reports = watchdog(lambda: deploy(link, plan, log=lambda _: None), 40.0, what="deploy")
    assert sum(r.param_resends for r in reports.values()) > 0
    for server in drones:
        server.faults.set_loss(0.0)
        assert server.model.get_param("clae.goalY") == 2.0
        assert len(server.model.obstacles) == 4


def test_wrong_bundle_is_refused_and_nothing_written(bridge, velocity_bundle,
                                                     app_names) -> None:
    """Drones running the velocity/clae weights refuse the multiplicative bundle: one
    error naming every drone and both hashes, and no param is written anywhere."""
    drones, link = bridge(8, velocity_bundle.weights_hash)
    other = load_bundle_info(MULTIPLICATIVE)
    assert other.weights_hash != velocity_bundle.weights_hash
    plan = DeployPlan(spec_for(drones.uris), other, app_names)
    with pytest.raises(DeployRefused) as caught:
        watchdog(lambda: deploy(link, plan, log=lambda _: None), 30.0, what="deploy")
    text = str(caught.value)
    assert "nothing was written" in text and text.count("runs weights") == 8
    assert f"0x{velocity_bundle.weights_hash:08x}" in text and f"0x{other.weights_hash:08x}" \
        in text
    assert all(s.stats["param_set"] == 0 and s.stats["appchannel_rx"] == 0 for s in drones)


def test_firmware_without_weights_hash_is_refused(bridge, velocity_bundle, app_names) -> None:
    """A firmware that does not expose ``clae.wHash`` (builds before it) cannot prove its
    weights: refused."""
    drones, link = bridge(2, None)
    plan = DeployPlan(spec_for(drones.uris), velocity_bundle, app_names)
    with pytest.raises(DeployRefused, match=r"has no param clae\.wHash"):
        watchdog(lambda: deploy(link, plan, log=lambda _: None), 20.0, what="deploy")
    assert all(s.stats["param_set"] == 0 for s in drones)


def test_behavior_other_than_the_bundles_is_refused(velocity_bundle, app_names) -> None:
    """A swarm file asking for formation with the velocity bundle is refused before any
    connection."""
    uris = [f"udp://127.0.0.1:{19990 + i}" for i in range(4)]
    with pytest.raises(DeployRefused, match="trained for 'velocity'"):
        DeployPlan(spec_for(uris, behavior="formation"), velocity_bundle, app_names)


def test_connect_gives_up_on_a_silent_drone_and_retries(toc_cache) -> None:
    """A drone that never answers: ``open_link`` would wait forever; the bridge ends each
    attempt after ``connect_timeout`` and names the drone (the other link is closed). A
    drone that was silent only during the first attempt connects on the second."""
    with soft_swarm(2, None) as drones:
        drones[1].silence()
        link = SwarmLink(drones.uris, toc_cache, connect_timeout=1.0, log=lambda _: None)
        with pytest.raises(BridgeError, match=r"1 of 2 drone\(s\) did not connect: cf1 .*no "
                                              r"answer within 1 s"):
            watchdog(link.open, 10.0, what="SwarmLink.open")  # gives up, does not hang
        link = SwarmLink(drones.uris, toc_cache, connect_timeout=1.0, log=lambda _: None)
        threading.Timer(0.4, drones[1].resume).start()
        watchdog(link.open, 10.0, what="SwarmLink.open")
        try:
            assert link.drones[1].params is not None
            assert watchdog(lambda: link.drones[1].params.read("clae.goalZ"), 5.0) == 1.0
        finally:
            watchdog(link.close, 10.0, what="SwarmLink.close")
