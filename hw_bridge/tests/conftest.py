"""Fixtures of the hw_bridge tests: cflib's drivers, software swarms on free test ports
and cflib connections, always closed."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import cflib.crtp
import pytest
from cflib.crazyflie import Crazyflie
from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
from clae_hw.sitl import SoftSwarm
from hw_helpers import close_all, free_ports, watchdog


@pytest.fixture(scope="session", autouse=True)
def cflib_drivers() -> None:
    """cflib's link drivers, once."""
    cflib.crtp.init_drivers()


@pytest.fixture
def swarm() -> Iterator[Callable[..., SoftSwarm]]:
    """``swarm(n, **kwargs)``: a ``SoftSwarm`` on free test ports, closed afterwards."""
    made: list[SoftSwarm] = []

    def make(n: int = 1, **kwargs: Any) -> SoftSwarm:
        made.append(SoftSwarm(n, free_ports(n), **kwargs))
        return made[-1]

    yield make
    for s in made:
        s.close()


@pytest.fixture
def connect() -> Iterator[Callable[..., SyncCrazyflie]]:
    """``connect(uri, params=True, **crazyflie_kwargs)``: an open ``SyncCrazyflie`` (under
    a watchdog, and with its param values in unless ``params=False``), closed afterwards."""
    opened: list[SyncCrazyflie] = []

    def make(uri: str, params: bool = True, timeout: float = 10.0,
             **kwargs: Any) -> SyncCrazyflie:
        scf = SyncCrazyflie(uri, cf=Crazyflie(**kwargs))
        watchdog(scf.open_link, timeout, what=f"open_link({uri})")
        opened.append(scf)
        if params:
            watchdog(scf.wait_for_params, timeout, what=f"wait_for_params({uri})")
        return scf

    yield make
    close_all(opened)


@pytest.fixture(scope="session")
def velocity_bundle() -> Any:
    """The shipped velocity CLAE bundle's identity (weights hash, edit form, latents)."""
    from bridge_helpers import VELOCITY
    from clae_hw.bridge.bundle import load_bundle_info

    return load_bundle_info(VELOCITY)


@pytest.fixture(scope="session")
def app_names() -> Any:
    """The bridge's names, read from the firmware app source."""
    from clae_hw.bridge.names import load_names

    return load_names()


@pytest.fixture(scope="session")
def toc_cache(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """One cflib TOC cache for the bridge's tests."""
    return tmp_path_factory.mktemp("cflib-toc")


@pytest.fixture
def bridge(toc_cache: Any) -> Iterator[Callable[..., Any]]:
    """``bridge(n, weights_hash, model=ClaeAppModel, **swarm_kwargs)``: a software swarm
    (ports >= 19900) and an open ``SwarmLink`` to it, both closed afterwards."""
    from bridge_helpers import soft_swarm
    from clae_hw.bridge.link import SwarmLink

    made: list[tuple[Any, Any]] = []

    def make(n: int, weights_hash: int | None, **kwargs: Any) -> tuple[Any, Any]:
        drones = soft_swarm(n, weights_hash, **kwargs)
        link = SwarmLink(drones.uris, toc_cache, connect_timeout=5.0, param_timeout=0.1,
                         log=lambda _: None)
        made.append((drones, link))
        watchdog(link.open, 15.0, what=f"SwarmLink.open({n})")
        return drones, link

    yield make
    for drones, link in made:
        watchdog(link.close, 15.0, what="SwarmLink.close")
        drones.close()


@pytest.fixture
def pair() -> Iterator[tuple[Any, Any]]:
    """Two linked zenoh peer sessions on loopback (scouting off), as the SDK's telemetry
    tests open them: (listening, connecting)."""
    from clae_sdk.telemetry import listening_endpoints, loopback_options

    a = loopback_options(listen=["tcp/127.0.0.1:0"]).open()
    b = loopback_options(connect=[listening_endpoints(a)[0]]).open()
    yield a, b
    b.close()
    a.close()
