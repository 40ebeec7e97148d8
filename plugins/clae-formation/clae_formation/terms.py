"""The formation behavior's shape reward term."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from clae_formation.geometry import group_error_per_robot, neighbor_error, radial_error
from clae_sdk.interfaces import RewardTerm


def shape_error(pos: torch.Tensor, groups: torch.Tensor, side: float,
                alpha: tuple[float, float] = (0.6, 0.4),
                beta: tuple[float, float] = (0.75, 0.25)) -> torch.Tensor:
    """[E, N] ``alpha_grp E_G + alpha_loc (beta_nbr E_nbr + beta_rad E_rad)`` (m)."""
    return combine_shape(group_error_per_robot(pos, groups, side),
                         neighbor_error(pos, groups, side), radial_error(pos, groups, side),
                         alpha, beta)


def combine_shape(group: torch.Tensor, neighbor: torch.Tensor, radial: torch.Tensor,
                  alpha: tuple[float, float] = (0.6, 0.4),
                  beta: tuple[float, float] = (0.75, 0.25)) -> torch.Tensor:
    """The shape error from its three parts (each [E, N], m)."""
    return alpha[0] * group + alpha[1] * (beta[0] * neighbor + beta[1] * radial)


@dataclass
class FormationShape(RewardTerm):
    """``-(0.6 E_G + 0.4 (0.75 E_nbr + 0.25 E_rad))`` per robot; ``context`` must offer
    ``groups`` [N] and ``side`` (a :class:`~clae_formation.behavior.FormationContext`)."""

    name: str = "formation_shape"
    alpha: tuple[float, float] = (0.6, 0.4)
    beta: tuple[float, float] = (0.75, 0.25)

    def compute(self, state: Any, context: Any) -> torch.Tensor:
        return -shape_error(state.pos, context.groups, context.side, self.alpha, self.beta)
