"""Registers the shipped simulator scenarios."""

from clae_scenarios.cameras import Cameras
from clae_scenarios.o_random import ORandom
from clae_scenarios.squares import RandomToSquare, SquareToSquare
from clae_sdk.hookspecs import hookimpl

__all__ = ["Cameras", "ORandom", "RandomToSquare", "SquareToSquare"]

_DESCRIPTIONS = {
    ORandom: "QuadSwarm o_random: random obstacles, starts and goals in free cells",
    SquareToSquare: "two 4-drone groups fly from one 0.5 m square to another",
    RandomToSquare: "random starts, 0.5 m square goals per 4-drone group",
    Cameras: "three cameras (radius 2.5 m) over o_random; starts and goals out of sight",
}


@hookimpl
def clae_register_scenarios(register):
    for cls, description in _DESCRIPTIONS.items():
        register(name=cls.name, item=cls(), description=description)
