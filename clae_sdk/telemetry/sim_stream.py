"""Streaming simulator episodes into telemetry: the world, every step of one env, outcomes."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import torch

from clae_sdk.telemetry.publisher import TelemetryPublisher

ParamsSource = Callable[[], "torch.Tensor | None"]


class EditStream:
    """How the edit of a steering method goes into the ``gains``/``offsets``/``latents`` of
    its robots' state records.

    ``form``: the :class:`~clae_sdk.edits.EditForm` (``identity(k)``, ``num_params(k)``);
    ``latents``: the selected latent indices; ``params``: a function returning the edit
    params in force, ``[E, N, P]``, ``[N, P]`` or ``[P]``, or ``None`` while there is none:
    before the steering policy's first decision of an episode the records carry the form's
    identity (gain 1, offset 0), never zeros. Forms with ``P = 2k`` params are read as
    ``[m_1..m_k, c_1..c_k]`` (affine), forms with ``P = k`` as gains with offsets 0
    (multiplicative); forms with any other count (``fixed_scalar``: none) are not streamed.
    """

    def __init__(self, form: Any, latents: Sequence[int] | torch.Tensor,
                 params: ParamsSource | None = None):
        self.form = form
        self.latents = [int(i) for i in torch.as_tensor(latents).reshape(-1).tolist()]
        self.params = params
        k = len(self.latents)
        self.num_params = int(form.num_params(k))
        if k == 0 or self.num_params not in (k, 2 * k):
            raise ValueError(f"edit form {getattr(form, 'name', form)!r} with {k} latents has "
                             f"{self.num_params} params: only k (gains) or 2k (gains, "
                             "offsets) can be streamed")
        self.identity = torch.as_tensor(form.identity(k), dtype=torch.float32).reshape(-1)

    def fields(self, env: int, n: int, params: torch.Tensor | None = None) -> dict[str, Any]:
        """``gains``, ``offsets`` [n, k] and ``latents`` [k] of env ``env`` for ``publish_step``
        (``params``: this step's, else what :attr:`params` returns; ``None``: identity)."""
        if params is None and self.params is not None:
            params = self.params()
        k = len(self.latents)
        if params is None:
            values = self.identity.expand(n, -1)
        else:
            values = torch.as_tensor(params).detach()
            if values.dim() == 3:
                values = values[env]
            elif values.dim() == 1:  # the same params for every robot (a fixed edit)
                values = values.expand(n, -1)
            values = values.to("cpu", torch.float32).reshape(n, self.num_params)
        if self.num_params == 2 * k:
            gains, offsets = values[:, :k], values[:, k:]
        else:
            gains, offsets = values, torch.zeros(n, k)
        return {"gains": gains, "offsets": offsets, "latents": self.latents}


def edit_stream_of(method: Any) -> EditStream | None:
    """The :class:`EditStream` of ``method``'s edit: a steering method with ``form``,
    ``target.latents`` and the params it holds (``held``, ``None`` before its first
    decision, e.g. ``ClosedLoopMethod``; or fixed ``params``); None for one without."""
    form, target = getattr(method, "form", None), getattr(method, "target", None)
    if form is None or target is None or not len(target.latents):
        return None
    if hasattr(method, "held"):
        source: ParamsSource = lambda: method.held  # noqa: E731
    else:
        source = lambda: getattr(method, "params", None)  # noqa: E731
    try:
        return EditStream(form, target.latents, source)
    except ValueError:  # a form whose params are not per-latent gains/offsets
        return None


class SimTelemetry:
    """Publishes env ``env`` of a :class:`~clae_sdk.sim.core.Simulator` as it runs.

    Episode loops call ``start(sim)`` after a reset, ``step(sim, actions)`` after every
    ``sim.step`` and ``end(outcomes)`` when the episode is over; ``realtime`` paces the
    loop at wall-clock speed for live viewing. Steps pass the publisher's
    rate limit (``--telemetry-rate``) before any tensor is read, and a full send queue
    drops them: the loop never waits for the network. ``edit``: an :class:`EditStream`
    that adds the steering edit to every record (the identity before a decision).
    """

    def __init__(self, publisher: TelemetryPublisher, env: int = 0, realtime: bool = False,
                 edit: EditStream | None = None):
        self.publisher = publisher
        self.env = env
        self.realtime = realtime
        self.edit = edit
        self._wall_start = time.monotonic()

    @classmethod
    def for_method(cls, publisher: TelemetryPublisher, method: Any, env: int = 0,
                   realtime: bool = False) -> SimTelemetry:
        """A stream that carries ``method``'s edit when it has one: a steering method with
        ``form``, ``target.latents`` and the params it holds (``held``, ``None`` before its
        first decision, e.g. ``ClosedLoopMethod``; or fixed ``params``)."""
        return cls(publisher, env, realtime, edit_stream_of(method))

    def start(self, sim: Any) -> None:
        self._wall_start = time.monotonic()
        self.publisher.publish_world(sim.world, env=self.env)

    def step(self, sim: Any, actions: torch.Tensor, edits: dict[str, Any] | None = None,
             params: torch.Tensor | None = None) -> None:
        """Publish this step of env ``env`` (``edits``: gains, offsets, latents as given;
        ``params``: this step's edit params for :attr:`edit`)."""
        if self.realtime:  # watching live: hold the loop to wall-clock speed
            ahead = float(sim.state.time[self.env]) - (time.monotonic() - self._wall_start)
            if ahead > 0:
                time.sleep(ahead)
        if not self.publisher.due(self.env):
            self.publisher.stats.decimated += 1
            return
        s, e = sim.state, self.env
        drones = {"pos": s.pos[e], "vel": s.vel[e], "goal": s.goals[e],
                  "thrusts": (actions[e].clamp(-1, 1) + 1) / 2,
                  "collision": s.collided[e]}
        if edits is None and self.edit is not None:
            edits = self.edit.fields(e, int(s.pos.shape[1]), params)
        self.publisher.publish_step(float(s.time[e]), drones | (edits or {}), env=e)

    def end(self, outcomes: Any) -> None:
        """Publish the episode metrics of env ``env`` from the simulator's ``Outcomes``."""
        e = self.env
        self.publisher.publish_episode({
            "collision_free": bool(outcomes.collision_free[e]),
            "success_rate": float(outcomes.success_rate[e]),
            "goal_distance": float(outcomes.goal_distance[e].mean()),
        }, env=e)
