"""Fading the edit out near a cylinder, so the frozen policy's own avoidance flies there.

With an :class:`EditFade` ``(near, far)`` a robot flies the edit
``identity + w (p - identity)`` in place of its steering policy's ``p``, with
``w = clamp((d - near) / (far - near), 0, 1)`` and ``d`` the observation's obstacle SDF at
the robot (metres to the nearest cylinder's surface, the value the frozen policy reads):
the whole edit from ``far`` out, none within ``near``. The steering env flies through it
(:class:`~clae_sdk.steering.env.SteeringObservation`), and so do the evaluation of the
trained policy and the firmware; the distillation fits its teacher without it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch

from clae_sdk.errors import ClaeError
from clae_sdk.sim.observations import SDF_CENTER


@dataclass(frozen=True)
class EditFade:
    """The edit's weight falls from 1 at ``far`` to 0 at ``near`` metres from a cylinder."""

    near: float
    far: float

    def __post_init__(self) -> None:
        if not 0 <= self.near < self.far:
            raise ClaeError(f"fade_near and fade_far must satisfy 0 <= fade_near < fade_far "
                            f"(m), got {self.near} and {self.far}")

    @classmethod
    def from_settings(cls, near: float, far: float) -> EditFade | None:
        """The fade of the run settings ``fade_near`` / ``fade_far``; ``None`` when both
        are 0 (no fade)."""
        return None if far == 0 and near == 0 else cls(near, far)

    def weight(self, obs: torch.Tensor) -> torch.Tensor:
        """``[..., 1]`` the edit's weight for the base observations ``obs [..., 40]``."""
        d = obs[..., SDF_CENTER:SDF_CENTER + 1]
        return ((d - self.near) / (self.far - self.near)).clamp(0, 1)

    def apply(self, params: torch.Tensor, identity: torch.Tensor, obs: torch.Tensor
              ) -> torch.Tensor:
        """The edit ``params [..., P]`` faded toward ``identity [P]`` at ``obs``."""
        return identity + self.weight(obs).to(params.dtype) * (params - identity)


def fade_record(fade: EditFade | None) -> dict[str, list[float]]:
    """``{"fade": [near, far]}`` as a run records it, or ``{}`` without a fade."""
    return {} if fade is None else {"fade": [fade.near, fade.far]}


def fade_from_record(record: dict[str, Any], path: str | Path) -> EditFade | None:
    """The fade a ``steer_config.json`` (at ``path``, for errors) records, if any."""
    value = record.get("fade")
    if value is None:
        return None
    accepted = f"{path}: field 'fade' is {value!r}; accepted: [near, far], 0 <= near < far (m)"
    if (not isinstance(value, list) or len(value) != 2
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)):
        raise ClaeError(accepted)
    try:
        return EditFade(float(value[0]), float(value[1]))
    except ClaeError:
        raise ClaeError(accepted) from None
