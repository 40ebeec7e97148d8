"""The signal check: does a reward give PPO something to learn at a run's batch size?

PPO's policy gradient at one batch is ``g(A) = grad mean(-A_n log pi(u | s))`` with ``A_n``
the normalised advantages. Its norm has two parts: the signal (what the rewards say about
the actions) and the noise of a finite batch. Shuffling the advantages across the batch
keeps the noise and destroys the signal, so ``|g(A)| / mean_k |g(shuffle_k(A))|`` is about 1
for a reward that says nothing about the actions at that batch and grows with the signal
(``r^2 - 1`` estimates the signal-to-noise ratio squared, which grows with the batch).

:func:`diagnose` rolls a fresh policy (the run's head, width and start) out for a few
rollouts of the run's shape (``num_steps`` x agents), splits every step's reward into its
weighted parts (``info["reward_terms"]``: each task term, ``stability``, ``crash``; an env
without it is checked as a whole), and for each part and for the whole reward fits a critic
to its returns on half of the rollouts, scores it on the other half (explained variance),
computes GAE advantages with it and compares the gradient with real and shuffled
advantages. ``clae steer diagnose RUN.toml`` prints the table, a verdict per part and what
to change (docs/plugins.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import torch
from torch import nn

from clae_sdk.steering.actor_critic import ActorCritic, value_mlp
from clae_sdk.steering.env_protocol import BatchedEnv
from clae_sdk.steering.ppo import PPOConfig
from clae_sdk.steering.ppo_loss import gae, normalize_advantages

TOTAL = "total"
SIGNAL, WEAK, NOISE, ABSENT = "signal", "weak", "noise", "absent"
CLEAR_RATIO = math.sqrt(2.0)  # signal as large as the batch's noise
CRITIC_STEPS = 300


@dataclass
class PartSignal:
    """One reward part: its scale per decision, the critic's explained variance on held-out
    rollouts and the gradient ratio with its spread over the shuffles."""

    name: str
    mean: float
    std: float
    explained_variance: float
    ratio: float
    spread: float

    @property
    def verdict(self) -> str:
        """``signal`` (ratio at least sqrt 2: the signal as large as the noise), ``weak``
        (measurably above 1, beyond three shuffle spreads), ``noise``, or ``absent`` (the
        part was 0 throughout the rollouts, e.g. no crash happened)."""
        if self.std == 0.0:
            return ABSENT
        if self.ratio >= CLEAR_RATIO:
            return SIGNAL
        return WEAK if self.ratio > 1.0 + 3.0 * self.spread else NOISE

    def batch_for_signal(self, batch: int) -> int | None:
        """Decisions per update at which this part's signal would match the noise
        (``batch / (r^2 - 1)``); None when no signal is measurable here."""
        snr2 = self.ratio ** 2 - 1.0
        if self.verdict == NOISE or snr2 <= 0:
            return None
        return max(batch, math.ceil(batch / snr2))


@dataclass
class Diagnosis:
    """The check's result: one :class:`PartSignal` per reward part and for the total."""

    batch: int
    rollouts: int
    shuffles: int
    parts: list[PartSignal] = field(default_factory=list)

    def part(self, name: str) -> PartSignal:
        return next(p for p in self.parts if p.name == name)

    def advice(self) -> list[str]:
        """What to change, one line each (empty when the total has a clear signal)."""
        total, lines = self.part(TOTAL), []
        if total.verdict == SIGNAL:
            return lines
        needed = total.batch_for_signal(self.batch)
        if needed is not None:
            lines.append(f"the total's signal is {total.verdict}: about {needed} decisions per "
                         f"update (num_envs x robots x num_steps; now {self.batch}) would make "
                         "it as large as the noise")
        else:
            seen = math.sqrt((1.0 + 3.0 * total.spread) ** 2 - 1.0)
            lines.append(f"no signal is measurable at {self.batch} decisions per update (this "
                         f"check sees a signal-to-noise ratio down to about {seen:.2f}): try a "
                         "batch 4x larger (num_envs x robots x num_steps; more --rollouts "
                         "see smaller signals), or a reward whose terms the edits change "
                         "within a few decisions")
        if total.explained_variance < 0.1:
            lines.append(f"the critic explains {total.explained_variance:.2f} of the return's "
                         "variance: give the steering observation what the reward depends on "
                         "(the behavior's head)")
        for part in self.parts:
            if part.name != TOTAL and part.verdict in (SIGNAL, WEAK):
                lines.append(f"{part.name} alone carries a {part.verdict} signal (ratio "
                             f"{part.ratio:.3f}) that the other parts' noise hides: raise "
                             "its weight")
        return lines

    def table(self) -> str:
        """The parts as a plain-text table."""
        rows = [f"{'part':<18} {'mean':>10} {'std':>10} {'critic EV':>9} "
                f"{'grad ratio':>14}  verdict"]
        for p in self.parts:
            rows.append(f"{p.name:<18} {p.mean:>10.4g} {p.std:>10.4g} "
                        f"{p.explained_variance:>9.2f} {p.ratio:>7.3f} +-{p.spread:<5.3f}  "
                        f"{p.verdict}")
        return "\n".join(rows)


def _rollouts(env: BatchedEnv, model: ActorCritic, steps: int, seed: int
              ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, dict[str, torch.Tensor]]:
    """``steps`` decisions of every agent: observations ``[T, A, obs]``, stored samples
    ``[T, A, d]``, dones ``[T, A]`` and each reward part ``[T, A]`` (with ``total``)."""
    if hasattr(env, "record_terms"):
        env.record_terms = True
    obs = env.reset(seed=seed).float()
    observed, samples, dones, parts = [], [], [], {}
    with torch.no_grad():
        for _ in range(steps):
            dist = model.distribution(obs)
            u = dist.sample()
            out = env.step(dist.to_action(u))
            reward, done = out[1].float().reshape(-1), out[2].bool().reshape(-1)
            info = out[3] if len(out) > 3 else {}
            observed.append(obs)
            samples.append(u)
            dones.append(done)
            for name, value in {**info.get("reward_terms", {}), TOTAL: reward}.items():
                parts.setdefault(name, []).append(value.float().reshape(-1))
            obs = out[0].float()
    if hasattr(env, "record_terms"):
        env.record_terms = False
    return (torch.stack(observed), torch.stack(samples), torch.stack(dones),
            {name: torch.stack(values) for name, values in parts.items()})


def _fit_critic(obs: torch.Tensor, rewards: torch.Tensor, dones: torch.Tensor,
                fit: torch.Tensor, held: torch.Tensor, cfg: PPOConfig) -> tuple[nn.Module, float]:
    """A critic fitted to the lambda-returns of its own values on the steps ``fit`` (three
    rounds, as PPO's critic chases its targets), and its explained variance on ``held``."""
    critic = value_mlp(obs.shape[-1], cfg.hidden)
    optimizer = torch.optim.Adam(critic.parameters(), lr=1e-3)

    def returns() -> torch.Tensor:
        with torch.no_grad():
            values = critic(obs).squeeze(-1)
            return gae(rewards, values, dones, values[-1], cfg.gamma, cfg.gae_lambda) + values

    for _ in range(3):
        target = returns()
        for _ in range(CRITIC_STEPS // 3):
            loss = ((critic(obs[fit]).squeeze(-1) - target[fit]) ** 2).mean()
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
    target = returns()
    with torch.no_grad():
        pred, true = critic(obs[held]).squeeze(-1), target[held]
        var = float(true.var())
        ev = float("nan") if var == 0.0 else 1.0 - float((true - pred).var()) / var
    return critic, ev


def _gradient_ratio(model: ActorCritic, obs: torch.Tensor, samples: torch.Tensor,
                    adv: torch.Tensor, shuffles: int, generator: torch.Generator
                    ) -> tuple[float, float]:
    """``|g(A)| / mean |g(shuffled A)|`` and the shuffled norms' relative spread."""
    params = [*model.actor.parameters(), *model.head.parameters()]
    logp = model.distribution(obs).log_prob(samples)

    def norm(a: torch.Tensor) -> float:
        grads = torch.autograd.grad(-(normalize_advantages(a) * logp).mean(), params,
                                    retain_graph=True)
        return float(torch.sqrt(sum((g ** 2).sum() for g in grads)))

    real = norm(adv)
    shuffled = torch.tensor([norm(adv[torch.randperm(len(adv), generator=generator)])
                             for _ in range(shuffles)])
    return real / float(shuffled.mean()), float(shuffled.std() / shuffled.mean())


def diagnose(env: BatchedEnv, cfg: PPOConfig, rollouts: int = 4, shuffles: int = 8
             ) -> Diagnosis:
    """The signal check of ``env``'s reward for a fresh policy of ``cfg`` (module doc)."""
    if rollouts < 2 or shuffles < 2:
        raise ValueError(f"the signal check needs at least 2 rollouts and 2 shuffles, got "
                         f"{rollouts} and {shuffles}")
    torch.manual_seed(cfg.seed)
    model = ActorCritic(env.obs_dim, env.action_low, env.action_high, cfg.head, cfg.hidden,
                        start=getattr(env, "action_start", None),
                        start_concentration=cfg.start_concentration)
    steps = rollouts * cfg.num_steps
    obs, samples, dones, parts = _rollouts(env, model, steps, cfg.seed)
    if cfg.norm_obs:
        model.obs_norm.update(obs.reshape(-1, obs.shape[-1]))
    # the critic learns on the even rollouts and is scored on the odd ones
    rollout = torch.arange(steps) // cfg.num_steps
    fit, held = (rollout % 2 == 0), (rollout % 2 == 1)
    normed = model.obs_norm(obs)
    generator = torch.Generator().manual_seed(cfg.seed)
    result = Diagnosis(cfg.num_steps * env.num_agents, rollouts, shuffles)
    for name in [n for n in parts if n != TOTAL] + [TOTAL]:
        mean, std = float(parts[name].mean()), float(parts[name].std())
        if std == 0.0:  # never happened here: nothing to fit or to learn from
            result.parts.append(PartSignal(name, mean, std, math.nan, math.nan, math.nan))
            continue
        rewards = parts[name] * cfg.reward_scale
        critic, ev = _fit_critic(normed, rewards, dones, fit, held, cfg)
        with torch.no_grad():
            values = critic(normed).squeeze(-1)
            adv = gae(rewards, values, dones, values[-1], cfg.gamma, cfg.gae_lambda)
        ratio, spread = _gradient_ratio(model, obs.reshape(-1, obs.shape[-1]),
                                        samples.reshape(-1, samples.shape[-1]),
                                        adv.reshape(-1), shuffles, generator)
        result.parts.append(PartSignal(name, mean, std, ev, ratio, spread))
    return result
