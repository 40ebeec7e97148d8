"""Acting on the thrusts themselves: the control of the fine-tune and from-scratch
ablations, which train a navigation policy on a behavior's reward instead of steering it.

The action of each robot is its four thrusts ``u`` in ``[-1, 1]`` (what a policy outputs);
the observation is the robot's simulator observation followed by the behavior's head::

    [ o'                        (40)         what the navigation policy reads
      behavior.head(s', ctx)    (head_dim)   what the critic needs of the task ]

so that the trained policy keeps the base policy's input (it reads the first 40 values)
while its critic sees the task (teammates, references, cameras).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch

from clae_sdk.behavior import Behavior
from clae_sdk.policies.attention import OBS_DIM
from clae_sdk.steering.env import BoxActions

THRUSTS = 4


@dataclass
class ThrustControl(BoxActions):
    """The :class:`~clae_sdk.steering.env.Control` whose actions are the thrusts (a
    non-finite row is zero thrust commands)."""

    behavior: Behavior
    low: torch.Tensor
    high: torch.Tensor
    identity: torch.Tensor

    @classmethod
    def build(cls, behavior: Behavior, device: torch.device | str = "cpu") -> ThrustControl:
        """The box ``[-1, 1]^4``; a reset shows zero thrusts (the observation never does)."""
        ones = torch.ones(THRUSTS, device=device)
        return cls(behavior, -ones, ones, torch.zeros(THRUSTS, device=device))

    @property
    def dim(self) -> int:
        """``40 + head_dim``."""
        return OBS_DIM + self.behavior.head_dim

    @torch.no_grad()
    def __call__(self, state: Any, obs: torch.Tensor, context: Any,
                 params: torch.Tensor) -> torch.Tensor:
        """``[E, N, 40 + head_dim]``: the observations and the behavior's head."""
        return torch.cat([obs.float(), self.behavior.head(state, context).float()], -1)

    def thrusts(self, obs: torch.Tensor, params: torch.Tensor) -> torch.Tensor:
        """The actions themselves, clamped (non-finite rows zero)."""
        return self.next_params(params)
