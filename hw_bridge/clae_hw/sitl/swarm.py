"""``SoftSwarm``: N software Crazyflies on consecutive ports, one reactor thread for all."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from types import TracebackType

from clae_hw.appsource import FirmwareTocs, load_tocs
from clae_hw.model import DroneModel
from clae_hw.sitl.faults import Faults
from clae_hw.sitl.hover import HoverModel
from clae_hw.sitl.reactor import Reactor
from clae_hw.sitl.server import SoftCrazyflie

BASE_PORT = 19850


class SoftSwarm:
    """Drones ``0..n-1`` on ``base_port + i``; ``make_model(i, tocs)`` builds each model
    (default: a ``HoverModel`` with the TOC's param defaults, starting at ``(spacing*i, 0,
    0)``). ``loss`` / ``latency_ms`` / ``seed`` give each drone its own ``Faults``
    (seed ``seed + i``)."""

    def __init__(self, n: int, base_port: int = BASE_PORT, host: str = "127.0.0.1", *,
                 make_model: Callable[[int, FirmwareTocs], DroneModel] | None = None,
                 loss: float = 0.0, latency_ms: float = 0.0, seed: int = 0,
                 spacing: float = 0.5, tocs: FirmwareTocs | None = None) -> None:
        if n < 1:
            raise ValueError(f"a swarm needs at least one drone, got {n}")
        self.tocs = tocs if tocs is not None else load_tocs()
        if make_model is None:
            def make_model(i: int, tocs: FirmwareTocs) -> DroneModel:
                return HoverModel(params=tocs.params.defaults(), start=(spacing * i, 0.0, 0.0))
        self.reactor = Reactor("clae-hw-swarm")
        self.servers: list[SoftCrazyflie] = []
        try:
            for i in range(n):
                self.servers.append(SoftCrazyflie(
                    make_model(i, self.tocs), base_port + i, host, tocs=self.tocs,
                    faults=Faults(loss=loss, latency_ms=latency_ms, seed=seed + i),
                    reactor=self.reactor))
        except BaseException:
            self.close()
            raise

    @property
    def uris(self) -> list[str]:
        """The cflib URIs, in drone order."""
        return [s.uri for s in self.servers]

    @property
    def models(self) -> list[DroneModel]:
        """The drones' models, in drone order."""
        return [s.model for s in self.servers]

    def __len__(self) -> int:
        return len(self.servers)

    def __getitem__(self, i: int) -> SoftCrazyflie:
        return self.servers[i]

    def __iter__(self) -> Iterator[SoftCrazyflie]:
        return iter(self.servers)

    def close(self) -> None:
        """Close every server, then the reactor."""
        for server in self.servers:
            server.close()
        self.reactor.close()

    def __enter__(self) -> SoftSwarm:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
