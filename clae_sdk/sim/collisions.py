"""Contact detection. A collision is counted when a contact starts (absent the step before).

Drone-drone: 3-D centre distance <= 2 arm (0.0919 m). Drone-obstacle: xy distance to the
cylinder axis <= arm + radius (0.346 m). Wall/ceiling: the position was clipped to the room's
x/y bounds or its ceiling. Floor: the centre is at or below ``arm`` (0.046 m).
"""

from __future__ import annotations

import torch


def drone_contacts(dist: torch.Tensor, arm: float, eye: torch.Tensor) -> torch.Tensor:
    """[N, N, E] bool from pair distances, symmetric, false on the diagonal (``eye`` [N, N, 1])."""
    return (dist <= 2.0 * arm) & ~eye


def obstacle_contacts(dist_xy: torch.Tensor, arm: float, radius: float) -> torch.Tensor:
    """[N, O, E] bool from the xy distances of drones to obstacle axes."""
    return dist_xy <= arm + radius


def wall_contacts(pos: torch.Tensor, low: torch.Tensor, high: torch.Tensor) -> torch.Tensor:
    """[N, E] bool: at an x/y bound of the room or at its ceiling (positions are clipped)."""
    return (pos[:2] <= low[:2]).any(0) | (pos >= high).any(0)


def fresh(contact: torch.Tensor, previous: torch.Tensor) -> torch.Tensor:
    """Contacts that were absent at the previous step."""
    return contact & ~previous
