"""The batched multi-Crazyflie simulator (QuadSwarm physics), scenarios and standard APIs.

Start with :class:`Simulator`; see docs/simulator.md.
"""

from clae_sdk.sim.core import Simulator
from clae_sdk.sim.params import CrazyflieParams, SimConfig
from clae_sdk.sim.scenario import Scenario, ScenarioError, get_scenario
from clae_sdk.sim.state import SimState
from clae_sdk.sim.world import World

__all__ = ["CrazyflieParams", "Scenario", "ScenarioError", "SimConfig", "SimState",
           "Simulator", "World", "get_scenario"]
