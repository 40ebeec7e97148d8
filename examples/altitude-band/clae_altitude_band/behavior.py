"""The altitude-band behavior: fly to the goal, but keep the height inside ``[low, high]``."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import torch

from clae_altitude_band.band import outside_band
from clae_sdk.interfaces import Behavior, start_distance


@dataclass(frozen=True)
class AltitudeBandConfig:
    """The band and the two task reward weights."""

    low: float = 1.0
    """lower edge of the band (m)"""
    high: float = 2.0
    """upper edge of the band (m)"""
    w_band: float = 2.0
    """weight of the band term -(metres outside the band)"""
    w_goal: float = 0.5
    """weight of the goal term -|g - p| / |g - p_0| (-1 at the start, 0 at the goal)"""


class AltitudeBandBehavior(Behavior):
    """Stay inside the altitude band on the way to the goal.

    Context: the initial goal distances ``|g - p_0|`` [E, N]. Head [E, N, 6]:
    ``[z - low, high - z, v_z, g - p]``. Task reward ``w_band * -outside + w_goal *
    -|g - p| / |g - p_0|``.
    """

    name = "altitude_band"
    scenario = "o_random"
    head_dim = 6
    probe_metrics = ("altitude",)
    task_term_names = ("band", "goal")

    def __init__(self, config: AltitudeBandConfig | None = None):
        """The behavior with ``config`` (default: the band [1, 2] m, ``w_band=2``,
        ``w_goal=0.5``)."""
        self.config = config or AltitudeBandConfig()

    def reset(self, state: Any, world: Any) -> torch.Tensor:
        """[E, N] initial goal distances, from the world only (so a resumed run rebuilds
        the same context mid-episode)."""
        return start_distance(world)

    def head(self, state: Any, context: torch.Tensor) -> torch.Tensor:
        """[E, N, 6] ``[z - low, high - z, v_z, g - p]``."""
        z = state.pos[..., 2:3]
        return torch.cat([z - self.config.low, self.config.high - z, state.vel[..., 2:3],
                          state.goals - state.pos], -1)

    def task_reward(self, state: Any, context: torch.Tensor
                    ) -> list[tuple[float, torch.Tensor]]:
        """``[(w_band, -outside), (w_goal, -|g - p| / |g - p_0|)]``, each [E, N]."""
        band = outside_band(state.pos[..., 2], self.config.low, self.config.high)
        goal = (state.goals - state.pos).norm(dim=-1) / context
        return [(self.config.w_band, -band), (self.config.w_goal, -goal)]

    def record_columns(self, state: Any, context: torch.Tensor) -> dict[str, torch.Tensor]:
        """The ``position`` [E, N, 3] that :meth:`metrics` and the ``altitude`` probe read."""
        return {"position": state.pos}

    def metrics(self, record: Mapping[str, torch.Tensor]) -> dict[str, float]:
        """Means over the record's rows: ``band_violation`` (metres outside the band) and
        ``time_outside_band`` (fraction of rows outside it)."""
        z = torch.as_tensor(record["position"])[..., 2].double()
        outside = outside_band(z, self.config.low, self.config.high)
        return {"band_violation": float(outside.mean()),
                "time_outside_band": float((outside > 0).double().mean())}
