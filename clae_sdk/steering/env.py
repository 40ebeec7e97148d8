"""The steering environment: simulator + frozen base policy + SAE edit + behavior reward.

A :class:`~clae_sdk.steering.env_protocol.BatchedEnv` for :func:`train_ppo`. Agents are
the robots of every env, flattened **env-major**: agent ``a = env * num_drones + robot``
(``tensor.reshape(E * N, ...)`` of an ``[E, N, ...]`` tensor).

The episodes, rewards and checkpoints are :class:`BehaviorEnv`'s, which acts through a
:class:`Control`: :class:`SteeringEnv` is the one whose control is an SAE edit of the
frozen policy (:class:`SteeringObservation`, described below); the fine-tune and
from-scratch ablations act on the thrusts themselves
(:class:`~clae_sdk.steering.thrust_control.ThrustControl`).

One step of :class:`SteeringEnv`, for all robots at once (no loop over robots):

1. the action of each agent is its edit parameters ``p`` (``[A, P]``, in the edit form's
   bounds; clamped, and a non-finite row leaves that robot unedited);
2. ``x = F(o)`` at the base policy's intervention point, ``x' = form.apply(x, p, target)``
   (SAE encode, edit the selected latents, decode with the configured splice),
   ``u = G(x')`` (:func:`steered_actions`);
3. ``sim.step(u)``; reward ``steering_reward(behavior.task_reward(s', ctx), C, weights)``
   with ``C`` the robot's new drone and obstacle collisions of this step;
4. observation per agent, ``obs_dim = head_dim + k + P`` values::

       [ behavior.head(s', ctx)     (head_dim)   e.g. velocity: v - v*, p, g (9)
         l_S = E(F(o'))[S]          (k)          selected latents of the *unedited* x
         (p - low) / (high - low)   (P)          last step's clamped params, unit box ]

   (after a reset, ``p`` is the form's identity).

With ``action_repeat = K`` one env step holds the edit for ``K`` simulator steps (the
steering policy acts at ``100 / K`` Hz, the base policy still at 100 Hz): the reward is
the sum of the ``K`` per-step rewards and ``info["collisions"]`` the sum of their
collisions. ``K`` must divide the episode's steps.

All envs reset together when the simulator's episode ends (``episode_seconds``): that
step's ``done`` is true for every agent, ``info["truncated"]`` says it was a time limit,
``info["final_obs"]`` holds the observation before the reset, and
``info["episodic_return"]`` the finished returns ``[A]`` (empty on other steps). Then the
simulator moves on to its next episode and the behavior builds the new context.

``reset(seed)`` reseeds the simulator with ``seed`` (the worlds and noise of
``Simulator(..., seed=seed)``) and the behavior's generator with
:func:`~clae_sdk.behavior.behavior_generator`. ``state_dict`` / ``load_state_dict``
save and restore the simulator (state, observation, RNG, episode counters), the
behavior generator and the per-agent running values; the behavior context is rebuilt by
replaying its reset from the saved generator state, which is exact for behaviors whose
``reset`` takes ``generator=`` and reads only the world (e.g. velocity).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import torch
from torch import nn

from clae_sdk.behavior import Behavior, behavior_generator, reset_behavior
from clae_sdk.device import resolve_device
from clae_sdk.edits import EditForm, EditTarget, Splice
from clae_sdk.errors import ClaeError
from clae_sdk.intervention import InterventionPoint
from clae_sdk.rewards import RewardWeights, steering_reward
from clae_sdk.sae.base import SAEBasis
from clae_sdk.sim.core import Simulator
from clae_sdk.steering.fade import EditFade


@dataclass
class SteeringEnvConfig:
    """Simulator and splice settings; ``scenario=None`` takes the behavior's scenario."""

    num_envs: int = 64
    num_drones: int = 8
    scenario: str | None = None
    noise: bool = True
    episode_seconds: float = 15.0
    seed: int = 0
    splice: Splice = "reconstruction"
    action_repeat: int = 1
    fade_near: float = 0.0
    fade_far: float = 0.0
    device: str = "cpu"

    @property
    def fade(self) -> EditFade | None:
        """The edit's fade near cylinders (:mod:`~clae_sdk.steering.fade`; none with both
        distances 0)."""
        return EditFade.from_settings(self.fade_near, self.fade_far)


def steered_actions(policy: nn.Module, point: InterventionPoint, form: EditForm,
                    target: EditTarget, obs: torch.Tensor, params: torch.Tensor
                    ) -> torch.Tensor:
    """``u = G(form.apply(F(o), params, target))`` for ``obs [..., obs_dim]`` and
    ``params [..., P]`` with the same leading dimensions."""
    return point.run(policy, lambda x: form.apply(x, params, target).x, obs)


class BoxActions:
    """Actions in the box ``[low, high]`` with a neutral ``identity`` (the unedited policy,
    or zero thrusts): what a :class:`Control` keeps of the last action."""

    low: torch.Tensor
    high: torch.Tensor
    identity: torch.Tensor

    def initial_params(self, num_envs: int, num_drones: int) -> torch.Tensor:
        """``[E, N, P]`` identity parameters (what the observation shows after a reset)."""
        return self.identity.expand(num_envs, num_drones, -1).clone()

    def next_params(self, params: torch.Tensor) -> torch.Tensor:
        """The parameters the next observation shows: clamped, non-finite rows identity."""
        finite = params.isfinite().all(-1, keepdim=True)
        return torch.where(finite, params, self.identity).clamp(self.low, self.high)

    def unit(self, params: torch.Tensor) -> torch.Tensor:
        """``params`` in unit-box coordinates, ``(p - low) / (high - low)``."""
        return (params - self.low) / (self.high - self.low)


@dataclass
class SteeringObservation(BoxActions):
    """The per-robot steering observation ``[head, l_S, unit params]`` (module doc), shared
    by :class:`SteeringEnv` and the deterministic evaluation of a trained steering policy."""

    policy: nn.Module
    point: InterventionPoint
    form: EditForm
    target: EditTarget
    behavior: Behavior
    low: torch.Tensor
    high: torch.Tensor
    identity: torch.Tensor
    latents: torch.Tensor
    fade: EditFade | None = None

    @classmethod
    def build(cls, policy: nn.Module, point: InterventionPoint, form: EditForm,
              target: EditTarget, behavior: Behavior,
              device: torch.device | str = "cpu", fade: EditFade | None = None
              ) -> SteeringObservation:
        """The layout of ``form`` edits of ``target``'s latents, tensors on ``device``,
        flown through ``fade`` if one is given."""
        k = len(target.latents)
        low, high = form.bounds(k)
        return cls(policy, point, form, target, behavior, low.to(device, torch.float32),
                   high.to(device, torch.float32), form.identity(k).to(device, torch.float32),
                   target.latents.to(device), fade)

    @property
    def dim(self) -> int:
        """``head_dim + k + P``."""
        return self.behavior.head_dim + len(self.latents) + self.identity.numel()

    def latent_features(self, obs: torch.Tensor) -> torch.Tensor:
        """``[E, N, k]`` selected latents ``E(F(o))[S]`` of the unedited activation."""
        return self.target.sae.encode(self.point.read(self.policy, obs))[..., self.latents]

    @torch.no_grad()
    def __call__(self, state: Any, obs: torch.Tensor, context: Any,
                 params: torch.Tensor) -> torch.Tensor:
        """``[E, N, dim]`` for the simulator ``state``, its observations ``obs [E, N, 40]``,
        the behavior ``context`` and the last step's clamped ``params [E, N, P]``."""
        head = self.behavior.head(state, context)
        return torch.cat([head.float(), self.latent_features(obs).float(), self.unit(params)],
                         -1)

    def thrusts(self, obs: torch.Tensor, params: torch.Tensor) -> torch.Tensor:
        """The base policy's actions ``[E, N, 4]`` for ``obs [E, N, 40]`` under the edit
        ``params [E, N, P]`` (faded near cylinders by ``fade``, if any)."""
        if self.fade is not None:
            params = self.fade.apply(params, self.identity, obs)
        return steered_actions(self.policy, self.point, self.form, self.target, obs, params)


def reward_parts(behavior: Behavior, terms: Sequence[tuple[float, torch.Tensor]],
                 hits: torch.Tensor, weights: RewardWeights) -> dict[str, torch.Tensor]:
    """The steering reward of one simulator step split into its weighted parts: each task
    term (named by the behavior's ``task_term_names``, else ``task_<i>``), ``stability``
    (``-w_stab 1[C > 0]``) and ``crash`` (``-lambda_crash C``); they sum to
    :func:`~clae_sdk.rewards.steering_reward`."""
    names = tuple(behavior.task_term_names)
    parts = {names[i] if i < len(names) else f"task_{i}": weight * term
             for i, (weight, term) in enumerate(terms)}
    parts["stability"] = steering_reward([], hits, RewardWeights(weights.w_stab, 0.0))
    parts["crash"] = steering_reward([], hits, RewardWeights(0.0, weights.lambda_crash))
    return parts


class Control(Protocol):
    """What a :class:`BehaviorEnv` learns to act through: the action box, the per-robot
    observation and the thrusts an action gives (:class:`SteeringObservation`: SAE edits of
    the frozen policy; :class:`~clae_sdk.steering.thrust_control.ThrustControl`: the
    thrusts themselves)."""

    low: torch.Tensor
    high: torch.Tensor
    identity: torch.Tensor

    @property
    def dim(self) -> int: ...

    def initial_params(self, num_envs: int, num_drones: int) -> torch.Tensor: ...

    def next_params(self, params: torch.Tensor) -> torch.Tensor: ...

    def unit(self, params: torch.Tensor) -> torch.Tensor: ...

    def __call__(self, state: Any, obs: torch.Tensor, context: Any,
                 params: torch.Tensor) -> torch.Tensor: ...

    def thrusts(self, obs: torch.Tensor, params: torch.Tensor) -> torch.Tensor: ...


class BehaviorEnv:
    """The simulator with a behavior's reward, acted on through ``control`` (module doc:
    steps, action repeat, episodes, resets and checkpoints)."""

    def __init__(self, control: Control, behavior: Behavior,
                 config: SteeringEnvConfig | None = None,
                 weights: RewardWeights | None = None):
        self.config = cfg = config or SteeringEnvConfig()
        self.device = resolve_device(cfg.device)
        self.observation, self.behavior = control, behavior
        self.weights = weights or RewardWeights()
        self.action_low, self.action_high = control.low, control.high
        self.identity = control.identity
        self.num_params = control.identity.numel()
        self.scenario = cfg.scenario or behavior.scenario
        self.sim = Simulator(cfg.num_envs, cfg.num_drones, self.scenario, noise=cfg.noise,
                             seed=cfg.seed, device=self.device,
                             episode_seconds=cfg.episode_seconds)
        if cfg.action_repeat < 1 or self.sim.config.episode_steps % cfg.action_repeat:
            raise ClaeError(f"action_repeat={cfg.action_repeat} must be >= 1 and divide the "
                            f"episode's {self.sim.config.episode_steps} steps")
        self.num_agents = cfg.num_envs * cfg.num_drones
        self.obs_dim = control.dim
        self.generator = behavior_generator(cfg.seed)
        self.context: Any = None
        self.tick = 0
        self.before_sim_step: Callable[[], None] | None = None
        """called before each simulator step of :meth:`advance` (the distillation records
        every step an edit is held for with it); None: nothing"""
        self.record_terms = False
        """True: :meth:`advance` also returns ``info["reward_terms"]``, the reward split
        into its weighted parts ``[A]`` (:func:`reward_parts`; the signal check reads it)"""
        self.params = control.initial_params(cfg.num_envs, cfg.num_drones)
        self.episode_return = torch.zeros(self.num_agents, device=self.device)
        # step's constant outputs, made once: ``info["truncated"]`` by ``done`` (read-only
        # expanded views) and the empty ``info["episodic_return"]`` of the other steps
        self._truncated = tuple(torch.tensor(flag, device=self.device).expand(self.num_agents)
                                for flag in (False, True))
        self._no_returns = self.episode_return[:0].clone()
        self._start_episode()

    @property
    def episode_steps(self) -> int:
        return self.sim.config.episode_steps

    # ------------------------------------------------------------------ protocol
    @torch.no_grad()
    def reset(self, seed: int | None = None) -> torch.Tensor:
        """New episodes in every env (reseeded with ``seed``); returns ``obs [A, obs_dim]``."""
        if seed is not None:
            self.sim.reset(seed=seed)
            self.generator = behavior_generator(seed)
        else:
            self.sim.reset()
        self._start_episode()
        return self.observe()

    @torch.no_grad()
    def step(self, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor,
                                                   dict[str, Any]]:
        """Apply actions ``[A, P]``; returns ``(obs, reward [A], done [A], info)``."""
        return self.advance(actions)

    def advance(self, actions: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor,
                                                      torch.Tensor, dict[str, Any]]:
        """:meth:`step` with gradients: the reward keeps its autograd graph back to
        ``actions`` (and, through the simulator, to the actions since the last
        :meth:`detach`); the observations are detached."""
        e, n = self.config.num_envs, self.config.num_drones
        params = torch.as_tensor(actions).to(self.device, torch.float32)
        if tuple(params.shape) != (self.num_agents, self.num_params):
            raise ValueError(f"actions must have shape ({self.num_agents}, {self.num_params}) "
                             f"(agents, action values), got {tuple(params.shape)}")
        params = params.reshape(e, n, self.num_params)
        reward = collisions = None
        parts: dict[str, torch.Tensor] = {}
        for _ in range(self.config.action_repeat):
            if self.before_sim_step is not None:
                self.before_sim_step()
            self.sim.step(self.steer_step(self.sim.obs, params))
            self.tick += 1
            state = self.sim.state
            hits = state.new_drone_collision.int() + state.new_obstacle_collision.int()
            terms = self.behavior.task_reward(state, self.context)
            gained = steering_reward(terms, hits, self.weights)
            reward = gained if reward is None else reward + gained
            collisions = hits if collisions is None else collisions + hits
            if self.record_terms:
                for name, value in reward_parts(self.behavior, terms, hits, self.weights).items():
                    parts[name] = parts.get(name, 0.0) + value.detach()
        reward = reward.reshape(self.num_agents)
        self.params = self.observation.next_params(params.detach())
        self.episode_return += reward.detach()
        done = self.tick >= self.episode_steps
        truncated = self._truncated[done]
        info: dict[str, Any] = {"truncated": truncated, "episodic_return": self._no_returns,
                                "collisions": collisions.reshape(self.num_agents)}
        if self.record_terms:
            info["reward_terms"] = {k: v.reshape(self.num_agents) for k, v in parts.items()}
        if done:
            info["final_obs"] = self.observe()
            info["episodic_return"] = self.episode_return.clone()
            self.sim.reset()
            self._start_episode()
        return self.observe(), reward, truncated.clone(), info

    def detach(self) -> None:
        """Cut the autograd graph of :meth:`advance` here (the simulator's state)."""
        self.sim.detach()

    def proximity_penalty(self, margin: float, lookahead: float = 0.0) -> torch.Tensor:
        """``[A]`` the simulator's :meth:`~clae_sdk.sim.core.Simulator.proximity_penalty`
        of the current state, ``lookahead`` seconds ahead (with gradients, as
        :meth:`advance` leaves it)."""
        return self.sim.proximity_penalty(margin, lookahead).reshape(self.num_agents)

    # ------------------------------------------------------------------- pieces
    def steer_step(self, obs: torch.Tensor, params: torch.Tensor) -> torch.Tensor:
        """The thrusts ``[E, N, 4]`` for ``obs [E, N, 40]`` under the actions
        ``params [E, N, P]`` (also for deterministic evaluation of a steering policy)."""
        return self.observation.thrusts(obs, params)

    @torch.no_grad()
    def observe(self) -> torch.Tensor:
        """The observation ``[A, obs_dim]`` of the current state (see module doc)."""
        obs = self.observation(self.sim.state, self.sim.obs, self.context, self.params)
        return obs.reshape(self.num_agents, self.obs_dim)

    def _start_episode(self) -> None:
        """After a simulator reset: new behavior context, identity params, zero returns."""
        self._reset_rng = self.generator.get_state()
        self.context = reset_behavior(self.behavior, self.sim.state, self.sim.world,
                                      self.generator)
        self.tick = 0
        self.params = self.identity.expand_as(self.params).clone()
        self.episode_return.zero_()

    # --------------------------------------------------------------- checkpoint
    def state_dict(self) -> dict[str, Any]:
        """Simulator state, behavior generator (before the last reset), params, returns."""
        return {"sim": self.sim.state_dict(), "reset_rng": self._reset_rng.clone(),
                "tick": self.tick, "params": self.params.clone(),
                "episode_return": self.episode_return.clone()}

    @torch.no_grad()
    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a :meth:`state_dict`; the context is rebuilt by replaying its reset."""
        self.sim.load_state_dict(state["sim"])
        self.generator.set_state(state["reset_rng"].cpu())
        self._start_episode()
        self.tick = int(state["tick"])
        self.params = state["params"].to(self.device, torch.float32)
        self.episode_return = state["episode_return"].to(self.device, torch.float32)


class SteeringEnv(BehaviorEnv):
    """Steer the frozen ``policy`` through ``form`` edits of SAE latents ``latents``."""

    def __init__(self, policy: nn.Module, point: InterventionPoint, sae: SAEBasis,
                 form: EditForm, latents: Sequence[int] | torch.Tensor, behavior: Behavior,
                 config: SteeringEnvConfig | None = None,
                 weights: RewardWeights | None = None):
        config = config or SteeringEnvConfig()
        device = resolve_device(config.device)
        self.policy, self.point, self.form = policy.to(device), point, form
        self.sae = sae.to(device)
        for frozen in (self.policy, self.sae):  # gradients (advance) reach the edits only
            frozen.requires_grad_(False)
        self.target = EditTarget(self.sae, latents, config.splice)
        control = SteeringObservation.build(self.policy, point, form, self.target, behavior,
                                            device, config.fade)
        self.latents = control.latents
        self.action_start = control.identity  # PPO starts its policy at the unedited policy
        super().__init__(control, behavior, config, weights)
        width = point.read(self.policy, self.sim.obs).shape[-1]
        if width != self.sae.cfg.d_in:
            raise ClaeError(f"the SAE has d_in={self.sae.cfg.d_in}, but the policy's activation "
                            f"at {point.path!r} is {width}-d")
