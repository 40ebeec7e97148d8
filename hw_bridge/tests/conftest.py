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
