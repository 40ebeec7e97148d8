"""Steering methods compared in an evaluation, all acting at the base policy's
intervention point (``fused`` for ``base``): ``x = F(o)``, ``x' = edit(x)``, ``u = G(x')``.

* ``base``: the frozen policy, unedited.
* ``clae`` / ``multiplicative``: a trained steering policy (:class:`ClosedLoopMethod`)
  reads the steering observation exactly as :class:`~clae_sdk.steering.env.SteeringEnv`
  builds it, takes the head's deterministic action as the edit parameters (affine or
  multiplicative edit form) and edits through :func:`steered_actions` (faded near
  cylinders if its run was, :mod:`~clae_sdk.steering.fade`).
* ``sae``: the SAE reconstruction spliced in, nothing edited (``x' = D(E(x))``), through
  :func:`sae_splice_method`: how much the SAE alone changes the policy.
* ``fixed-scalar``: ``x' = x + alpha d_j`` (the ``fixed_scalar`` edit form of the
  ``clae-baselines`` plugin, 0 parameters per robot) through :class:`FixedEditMethod`.
* ``linear-probe``: ``x' = x + clip_eta(u_t)``, the minimum-norm move of a linear probe's
  reading to the behavior's target column (:class:`LinearProbeMethod`).

Evaluation calls ``start(sim, behavior, context)`` at every batch of episodes and
``actions(obs [E, N, 40], state, context) -> u [E, N, 4]`` every step.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import replace
from typing import Any

import torch
from torch import nn

from clae_sdk.behavior import Behavior, record_columns
from clae_sdk.edits import EditForm, EditTarget
from clae_sdk.errors import ClaeError
from clae_sdk.intervention import InterventionPoint
from clae_sdk.linear_probe import DEFAULT_ETA, LinearProbe
from clae_sdk.sae.base import SAEBasis
from clae_sdk.steering.actor_critic import ActorCritic
from clae_sdk.steering.env import SteeringObservation, steered_actions
from clae_sdk.steering.fade import EditFade, fade_record


class SteeringMethod(ABC):
    """A way of acting with the frozen policy; ``config()`` is recorded with its results."""

    name: str = "method"

    def start(self, sim: Any, behavior: Behavior, context: Any) -> None:  # noqa: B027
        """A new batch of episodes of ``sim`` begins, with the behavior's ``context``."""

    @abstractmethod
    def actions(self, obs: torch.Tensor, state: Any, context: Any) -> torch.Tensor:
        """Actions ``[E, N, 4]`` for observations ``obs [E, N, 40]`` of ``state``."""

    def config(self) -> dict[str, Any]:
        """The method's settings, JSON-serialisable."""
        return {}


class BaseMethod(SteeringMethod):
    """The frozen base policy, unchanged."""

    name = "base"

    def __init__(self, policy: nn.Module):
        self.policy = policy

    def actions(self, obs: torch.Tensor, state: Any, context: Any) -> torch.Tensor:
        return self.policy(obs)


class FixedEditMethod(SteeringMethod):
    """The same edit parameters ``params [P]`` for every robot and step."""

    def __init__(self, name: str, policy: nn.Module, point: InterventionPoint, form: EditForm,
                 target: EditTarget, params: torch.Tensor | None = None,
                 settings: dict[str, Any] | None = None):
        self.name, self.policy, self.point, self.form, self.target = (name, policy, point,
                                                                      form, target)
        k = len(target.latents)
        self.params = form.identity(k).float() if params is None else params.float()
        self.settings = settings or {}

    def actions(self, obs: torch.Tensor, state: Any, context: Any) -> torch.Tensor:
        params = self.params.to(obs.device).expand(*obs.shape[:-1], -1)
        return steered_actions(self.policy, self.point, self.form, self.target, obs, params)

    def config(self) -> dict[str, Any]:
        return dict(self.settings)


def sae_splice_method(policy: nn.Module, point: InterventionPoint, sae: SAEBasis
                      ) -> FixedEditMethod:
    """``x' = D(E(x))``: the registered ``affine`` form on no latents, reconstruction splice."""
    from clae_sdk.plugins import get_registry

    form = get_registry().get("edit_forms", "affine")
    return FixedEditMethod("sae", policy, point, form, EditTarget(sae, [], "reconstruction"),
                           settings={"splice": "reconstruction"})


def fixed_scalar_method(policy: nn.Module, point: InterventionPoint, sae: SAEBasis,
                        latent: int, alpha: float, normalize: bool = True) -> FixedEditMethod:
    """``x' = x + alpha d_j`` with the registered ``fixed_scalar`` edit form."""
    from clae_sdk.plugins import get_registry

    form = replace(get_registry().get("edit_forms", "fixed_scalar"), alpha=float(alpha),
                   latent=int(latent), normalize=normalize)
    target = EditTarget(sae, [int(latent)], "error_preserving")
    return FixedEditMethod("fixed-scalar", policy, point, form, target,
                           settings={"alpha": float(alpha), "latent": int(latent),
                                     "normalize": normalize})


class ClosedLoopMethod(SteeringMethod):
    """A trained steering policy choosing ``form`` edits of the target's latents every
    ``action_repeat`` steps (holding them in between, as its steering env did)."""

    def __init__(self, name: str, actor: ActorCritic, policy: nn.Module,
                 point: InterventionPoint, form: EditForm, target: EditTarget,
                 behavior: Behavior, device: str | torch.device = "cpu",
                 settings: dict[str, Any] | None = None, action_repeat: int = 1,
                 fade: EditFade | None = None):
        self.name, self.actor, self.policy, self.point, self.form, self.target = (
            name, actor, policy, point, form, target)
        self.observation = SteeringObservation.build(policy, point, form, target, behavior,
                                                     device, fade)
        num_params = form.num_params(len(target.latents))
        if (actor.obs_dim, actor.action_dim) != (self.observation.dim, num_params):
            raise ClaeError(f"the steering policy takes obs_dim={actor.obs_dim} and gives "
                            f"{actor.action_dim} params, but behavior {behavior.name!r} with "
                            f"{len(target.latents)} latents and edit form {form.name!r} needs "
                            f"obs_dim={self.observation.dim} and {num_params} params")
        self.params = self.observation.initial_params(1, 1)
        self.held: torch.Tensor | None = None
        self.settings = settings or {}
        self.action_repeat, self.tick = int(action_repeat), 0

    def start(self, sim: Any, behavior: Behavior, context: Any) -> None:
        self.params = self.observation.initial_params(sim.num_envs, sim.num_drones)
        self.held, self.tick = None, 0

    def actions(self, obs: torch.Tensor, state: Any, context: Any) -> torch.Tensor:
        e, n = obs.shape[:2]
        if self.tick % self.action_repeat == 0:  # start() resets the tick
            steering_obs = self.observation(state, obs, context, self.params)
            params = self.actor.act(steering_obs.reshape(e * n, -1), deterministic=True)
            self.held = params.reshape(e, n, -1)
            self.params = self.observation.next_params(self.held)
        self.tick += 1
        return self.observation.thrusts(obs, self.held)

    def config(self) -> dict[str, Any]:
        return {"edit": self.form.name, "latents": [int(j) for j in self.target.latents],
                "splice": self.target.splice, "action_repeat": self.action_repeat,
                **fade_record(self.observation.fade), **self.settings}


class LinearProbeMethod(SteeringMethod):
    """``x' = x + clip_eta(u_t)``: move the probe's reading to the behavior's target column."""

    name = "linear-probe"

    def __init__(self, policy: nn.Module, point: InterventionPoint, probe: LinearProbe,
                 eta: float | None = DEFAULT_ETA, settings: dict[str, Any] | None = None):
        self.policy, self.point, self.probe, self.eta = policy, point, probe, eta
        self.behavior: Behavior | None = None
        self.settings = settings or {}

    def start(self, sim: Any, behavior: Behavior, context: Any) -> None:
        self.behavior = behavior
        self.probe = self.probe.to(sim.device)

    def target_value(self, state: Any, context: Any) -> torch.Tensor:
        """``y*``: the behavior's record column named by the probe's target."""
        if self.behavior is None:
            raise ClaeError("LinearProbeMethod.start must be called before actions")
        columns = record_columns(self.behavior, state, context)
        name = self.probe.target.target
        if name not in columns:
            raise ClaeError(f"behavior {self.behavior.name!r} has no record column {name!r} "
                            f"for the linear probe's target; columns: "
                            f"{', '.join(sorted(columns)) or '(none)'}")
        return columns[name]

    def actions(self, obs: torch.Tensor, state: Any, context: Any) -> torch.Tensor:
        y_star = self.target_value(state, context)
        return self.point.run(self.policy,
                              lambda x: x + self.probe.perturbation(x, y_star, self.eta), obs)

    def config(self) -> dict[str, Any]:
        return {"eta": self.eta, "column": self.probe.target.column,
                "target": self.probe.target.target, "ridge": self.probe.ridge, **self.settings}
