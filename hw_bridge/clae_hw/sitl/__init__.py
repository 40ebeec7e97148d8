"""Software Crazyflies: CRTP over UDP for unmodified cflib (``udp://127.0.0.1:19850+N``)."""

from clae_hw.sitl.clae_app import ClaeAppModel, with_weights_hash
from clae_hw.sitl.faults import Faults
from clae_hw.sitl.hover import HoverModel
from clae_hw.sitl.reactor import Reactor
from clae_hw.sitl.server import SoftCrazyflie
from clae_hw.sitl.swarm import SoftSwarm

__all__ = ["ClaeAppModel", "Faults", "HoverModel", "Reactor", "SoftCrazyflie", "SoftSwarm",
           "with_weights_hash"]
