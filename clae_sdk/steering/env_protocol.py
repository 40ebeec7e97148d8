"""What ``train_ppo`` needs from an environment: a batched torch env of many agents.

All agents (envs x robots, flattened) share one policy. Tensors live on the trainer's
device. ``step`` auto-resets: for an agent whose ``done`` is true the returned observation
is already the first observation of its next episode.

``step`` returns ``(obs, reward, done)`` or ``(obs, reward, done, info)``; ``info`` keys
the trainer reads, all optional:

* ``"episodic_return"``: 1-D tensor of the returns of the episodes that ended this step
  (otherwise the trainer sums rewards per agent itself);
* ``"truncated"``: ``[A]`` bool, the ``done`` agents whose episode hit a time limit rather
  than terminating; their last reward is bootstrapped with ``gamma * V(s_final)``;
* ``"final_obs"``: ``[A, obs_dim]``, the observation reached before the auto-reset (used
  for that bootstrap; without it the value of the observation the last action was taken
  from stands in, as rsl_rl does).

Without ``"truncated"`` every ``done`` counts as a termination (no bootstrap).

An env that also has ``state_dict()`` and ``load_state_dict(state)`` (see
:class:`RestorableEnv`) is checkpointed with the trainer, which makes ``resume`` reproduce
an uninterrupted run exactly on CPU.

An env that also has ``advance`` and ``detach`` (see :class:`DifferentiableEnv`) can be
warm-started on its reward's gradient (:mod:`clae_sdk.steering.warm_start`).
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import torch

StepResult = (tuple[torch.Tensor, torch.Tensor, torch.Tensor]
              | tuple[torch.Tensor, torch.Tensor, torch.Tensor, dict[str, Any]])


@runtime_checkable
class BatchedEnv(Protocol):
    """A batch of ``num_agents`` agents with a box action space (see the module docstring)."""

    obs_dim: int
    num_agents: int
    action_low: torch.Tensor  # [act_dim]
    action_high: torch.Tensor  # [act_dim]
    # Optional ``action_start`` [act_dim]: the action the policy starts at (its head's
    # deterministic action at initialisation), e.g. the identity edit.

    def reset(self, seed: int | None = None) -> torch.Tensor:
        """Start every agent's episode afresh; returns ``obs [A, obs_dim]``."""
        ...

    def step(self, actions: torch.Tensor) -> StepResult:
        """Apply ``actions [A, act_dim]``; returns ``(obs, reward [A], done [A] bool[, info])``."""
        ...


@runtime_checkable
class RestorableEnv(BatchedEnv, Protocol):
    """A :class:`BatchedEnv` whose full state (RNG included) can be saved and restored."""

    def state_dict(self) -> dict[str, Any]:
        """Everything needed to continue bit-identically (tensors, generator states)."""
        ...

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a state returned by :meth:`state_dict` (its tensors arrive on the CPU)."""
        ...


@runtime_checkable
class DifferentiableEnv(Protocol):
    """A batched env whose :meth:`advance` is ``step`` with gradients: the reward's graph
    reaches back to the actions since the last :meth:`detach`."""

    num_agents: int

    def reset(self, seed: int | None = None) -> torch.Tensor: ...

    def advance(self, actions: torch.Tensor) -> StepResult:
        """``(obs, reward, done[, info])`` as ``step`` returns them, ``reward`` with its graph."""
        ...

    def detach(self) -> None:
        """Cut the graph at the current state."""
        ...

    def proximity_penalty(self, margin: float) -> torch.Tensor:
        """``[A]`` a smooth penalty of how close each agent is to a contact (0 with every
        gap at least ``margin``), with its graph; needed only with a clearance weight. With
        a ``warm_start_lookahead`` it is called as ``proximity_penalty(margin, lookahead)``
        (seconds ahead), as :class:`~clae_sdk.steering.env.BehaviorEnv` offers."""
        ...
