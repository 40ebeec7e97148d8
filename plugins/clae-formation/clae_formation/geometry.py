"""Square-formation geometry of 4-robot groups: group, neighbour and radial errors.

Positions are ``[E, N, 3]`` (only x and y are used) and ``groups`` is ``[N]`` (the
formation group of each robot, every group of exactly four robots). All errors are in
metres, for a target square of side ``side``:

* group square error ``E_G``: the 6 pairwise xy distances of a group, sorted, against
  ``(s, s, s, s, s sqrt 2, s sqrt 2)`` (4 sides, 2 diagonals), mean absolute difference;
* neighbour error ``E_nbr``: a robot's 2 nearest teammates should be at ``s``, mean
  absolute difference;
* radial error ``E_rad``: a corner sits ``s / sqrt 2`` from the group's xy centre,
  absolute difference.
"""

from __future__ import annotations

import math

import torch

GROUP_SIZE = 4
PAIRS = ((0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3))


def members(groups: torch.Tensor) -> torch.Tensor:
    """[G, 4] robot indices of each group (groups in ascending id order)."""
    groups = torch.as_tensor(groups, dtype=torch.long).cpu()
    ids, counts = torch.unique(groups, return_counts=True)
    if bool((counts != GROUP_SIZE).any()):
        sizes = dict(zip(ids.tolist(), counts.tolist(), strict=True))
        raise ValueError(f"formation groups must have {GROUP_SIZE} robots each, got sizes {sizes}")
    return torch.argsort(groups, stable=True).view(-1, GROUP_SIZE)


def square_targets(side: float, dtype: torch.dtype = torch.float32,
                   device: torch.device | str = "cpu") -> torch.Tensor:
    """[6] sorted pairwise distances of a square of side ``side``."""
    d = math.sqrt(2.0) * side
    return torch.tensor([side] * 4 + [d, d], dtype=dtype, device=device)


def group_error(pos: torch.Tensor, groups: torch.Tensor, side: float) -> torch.Tensor:
    """[E, G] group square error ``E_G`` (m)."""
    xy = pos[..., :2][:, members(groups).to(pos.device)]  # [E, G, 4, 2]
    i, j = zip(*PAIRS, strict=True)
    d = (xy[:, :, list(i)] - xy[:, :, list(j)]).norm(dim=-1).sort(dim=-1).values
    return (d - square_targets(side, d.dtype, d.device)).abs().mean(-1)


def group_of(groups: torch.Tensor) -> torch.Tensor:
    """[N] position of each robot's group in :func:`members` order."""
    member = members(groups)
    index = torch.empty(member.numel(), dtype=torch.long)
    index[member.flatten()] = torch.arange(member.shape[0]).repeat_interleave(GROUP_SIZE)
    return index


def per_robot(values: torch.Tensor, groups: torch.Tensor) -> torch.Tensor:
    """[E, N, ...] value of each robot's group from [E, G, ...] group values."""
    return values[:, group_of(groups).to(values.device)]


def teammates(pos: torch.Tensor, groups: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The 3 teammates of every robot, nearest first in xy: indices [E, N, 3] and xy
    distances [E, N, 3]."""
    groups = torch.as_tensor(groups, dtype=torch.long, device=pos.device)
    xy = pos[..., :2]
    dist = (xy.unsqueeze(2) - xy.unsqueeze(1)).norm(dim=-1)  # [E, N, N]
    apart = groups.view(-1, 1) != groups.view(1, -1)
    apart = apart | torch.eye(groups.numel(), dtype=torch.bool, device=pos.device)
    near = dist.masked_fill(apart, math.inf).topk(GROUP_SIZE - 1, dim=-1, largest=False)
    return near.indices, near.values


def teammate_values(values: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """[E, N, 3, D] the ``values`` [E, N, D] of every robot's teammates ``index`` [E, N, 3]
    (:func:`teammates`' indices)."""
    rows = index.flatten(1).unsqueeze(-1).expand(-1, -1, values.shape[-1])
    return values.gather(1, rows).view(*index.shape, values.shape[-1])


def neighbor_error(pos: torch.Tensor, groups: torch.Tensor, side: float,
                   dist: torch.Tensor | None = None) -> torch.Tensor:
    """[E, N] neighbour error ``E_nbr`` (m): the 2 nearest teammates against ``side``
    (``dist``: :func:`teammates`' distances when the caller has them already)."""
    if dist is None:
        _, dist = teammates(pos, groups)
    return (dist[..., :2] - side).abs().mean(-1)


def group_centres(pos: torch.Tensor, groups: torch.Tensor) -> torch.Tensor:
    """[E, G, 2] xy centre of every group."""
    return pos[..., :2][:, members(groups).to(pos.device)].mean(2)


def radial_error(pos: torch.Tensor, groups: torch.Tensor, side: float) -> torch.Tensor:
    """[E, N] radial error ``E_rad`` (m) about the group's xy centre."""
    centre = per_robot(group_centres(pos, groups), groups)
    return ((pos[..., :2] - centre).norm(dim=-1) - side / math.sqrt(2.0)).abs()


def group_error_per_robot(pos: torch.Tensor, groups: torch.Tensor, side: float) -> torch.Tensor:
    """[E, N] group square error of each robot's group."""
    return per_robot(group_error(pos, groups, side), groups)
