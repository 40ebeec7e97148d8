"""The K nearest neighbours of each drone, QuadSwarm's way, as a [6 K, N, E] observation block.

Neighbours are ranked by ``|dp| + (dp / |dp|) . dv`` (distance plus closing velocity, with
``|dp|`` floored at 0.01), ``dp = p_j - p_i`` and ``dv = v_j - v_i``. Each neighbour adds
``[dp, dv]``, clipped to +-10 m and +-6 m/s. Missing neighbours (fewer than K others) are 0.
"""

from __future__ import annotations

import torch

from clae_sdk.sim.vec import dot

POS_CLIP = 10.0
VEL_CLIP = 6.0
MIN_DIST = 0.01


def neighbor_order(dp: torch.Tensor, dist: torch.Tensor, dv: torch.Tensor, eye: torch.Tensor,
                   k: int) -> torch.Tensor:
    """[N, k, E] indices of the k best-ranked other drones, best first.

    k successive ``min`` passes (cheaper than ``topk`` for the small k used here).
    """
    d = dist.clamp_min(MIN_DIST)
    key = (d + dot(dp, dv) / d).masked_fill(eye, float("inf"))
    ranks = torch.arange(key.shape[1], device=key.device).view(1, -1, 1)
    picked = []
    for _ in range(k):
        best = key.min(dim=1, keepdim=True).indices  # [N, 1, E]
        picked.append(best)
        key = key.masked_fill(ranks == best, float("inf"))
    return torch.cat(picked, dim=1)


def neighbor_block(dp: torch.Tensor, dist: torch.Tensor, dv: torch.Tensor, eye: torch.Tensor,
                   k: int) -> torch.Tensor:
    """[6 k, N, E] observation block: ``[dp, dv]`` of the best neighbour, then the next."""
    _, num_drones, _, num_envs = dp.shape
    found = min(k, num_drones - 1)
    if found <= 0:
        return dp.new_zeros(6 * k, num_drones, num_envs)
    idx = neighbor_order(dp, dist, dv, eye, found).unsqueeze(0).expand(3, -1, -1, -1)
    rel_p = dp.gather(2, idx).clamp(-POS_CLIP, POS_CLIP)  # [3, N, k, E]
    rel_v = dv.gather(2, idx).clamp(-VEL_CLIP, VEL_CLIP)
    block = torch.cat([rel_p, rel_v]).permute(2, 0, 1, 3)  # [k, 6, N, E]
    block = block.reshape(6 * found, num_drones, num_envs)
    if found < k:
        block = torch.cat([block, dp.new_zeros(6 * (k - found), num_drones, num_envs)])
    return block
