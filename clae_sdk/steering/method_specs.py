"""Building an evaluation method from a name and artifact paths (what ``clae eval`` takes).

``base`` needs nothing; ``sae`` (the base policy with the SAE reconstruction spliced in,
nothing edited: the check that the SAE keeps the policy's behavior) the SAE; ``clae`` /
``multiplicative`` a steering policy directory, the SAE and the latents it was trained with
(or a ``clae steer train`` run directory, whose ``steer_config.json`` gives them);
``fixed-scalar`` the SAE and latents (the first one is ``j``, the top latent of a probe
result); ``linear-probe`` a saved linear probe (or an
activation dataset to fit one on); ``fine-tune`` / ``scratch`` (the ablations that train the
navigation policy itself, :mod:`clae_sdk.steering.policy_training`) the trained policy as
``policy`` (a checkpoint directory, or the training run's ``policy/``). A missing
``alpha`` / ``eta`` is tuned with :mod:`clae_sdk.steering.sweep` and the sweep is returned
with the method's record.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from clae_sdk.behavior import Behavior
from clae_sdk.errors import ClaeError, UnknownNameError
from clae_sdk.eval import DEFAULT_BATCH
from clae_sdk.linear_probe import DEFAULT_RIDGE, ProbeTarget
from clae_sdk.steering.actor_critic import ActorCritic
from clae_sdk.steering.build import STEER_CONFIG, check_latents, record_sae
from clae_sdk.steering.fade import EditFade, fade_from_record
from clae_sdk.steering.methods import SteeringMethod
from clae_sdk.steering.policy_actor_critic import PolicyActorCritic
from clae_sdk.steering.policy_training import TRAININGS
from clae_sdk.steering.sweep import SWEEP_EPISODES, SWEEP_SEED, SWEEP_SEED_OFFSET

METHODS: tuple[str, ...] = ("base", "sae", "fixed-scalar", "linear-probe", "multiplicative",
                             "clae", "fine-tune", "scratch")
CLOSED_LOOP_EDITS = {"clae": "affine", "multiplicative": "multiplicative"}
TRAINED_POLICIES = tuple(TRAININGS)  # fine-tune, scratch
TRAINED_METHODS = (*CLOSED_LOOP_EDITS, *TRAINED_POLICIES)  # a run trains one of these


@dataclass
class MethodSpec:
    """A method by name and the artifacts it needs (``None`` alpha / eta: swept)."""

    method: str = "base"
    policy: str = "base"
    sae: Path | None = None
    latents: list[int] | None = None
    latents_option: str = "--latents"
    actor: Path | None = None
    splice: str = "reconstruction"
    action_repeat: int = 1
    fade: EditFade | None = None
    alpha: float | None = None
    eta: float | None = None
    linear_probe: Path | None = None
    activations: Path | None = None
    probe_target: ProbeTarget = field(default_factory=ProbeTarget)
    ridge: float = DEFAULT_RIDGE


@dataclass
class SweepSettings:
    """How a missing ``alpha`` / ``eta`` is tuned (see :mod:`clae_sdk.steering.sweep`)."""

    episodes: int = SWEEP_EPISODES
    seed: int = SWEEP_SEED
    batch: int = DEFAULT_BATCH
    scenario: str | None = None
    num_drones: int = 8
    episode_seconds: float = 15.0
    progress: bool = True

    @classmethod
    def beside(cls, seed: int, episodes: int, batch: int, scenario: str, num_drones: int,
               episode_seconds: float, progress: bool) -> SweepSettings:
        """The sweep of an evaluation on the worlds of ``seed``: ``episodes`` episodes of
        the worlds of ``seed + SWEEP_SEED_OFFSET``, otherwise the evaluation's settings."""
        return cls(episodes=episodes, seed=seed + SWEEP_SEED_OFFSET, batch=batch,
                   scenario=scenario, num_drones=num_drones, episode_seconds=episode_seconds,
                   progress=progress)


def spec_from_run(spec: MethodSpec, run: Path, behavior: str) -> MethodSpec:
    """``spec`` with what a training run made: for ``clae`` / ``multiplicative`` (a steer-train
    run) the actor, SAE, latents, policy and splice; for ``fine-tune`` / ``scratch`` the
    trained policy."""
    path = Path(run) / STEER_CONFIG
    try:
        record = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ClaeError(f"--run {run}: cannot read {path} ({exc})") from exc
    if spec.method not in TRAINED_METHODS:
        raise ClaeError(f"--run is for the trained methods ({', '.join(TRAINED_METHODS)}), "
                        f"not {spec.method!r}")
    trained = record.get("training") or next(
        (m for m, e in CLOSED_LOOP_EDITS.items() if e == record.get("edit")), None)
    if trained != spec.method:
        what = (f"trained edit {record.get('edit')!r}" if "edit" in record
                else f"is a {record.get('training')!r} training")
        hint = f"; use --method {trained}" if trained else ""
        raise ClaeError(f"{path}: the run {what}, not what --method {spec.method} "
                        f"evaluates{hint}")
    if record.get("behavior") != behavior:
        raise ClaeError(f"{path}: the run steers behavior {record.get('behavior')!r}, not "
                        f"{behavior!r}")
    if spec.method in TRAINED_POLICIES:
        return replace(spec, policy=str(Path(run) / PolicyActorCritic.artifact))
    try:
        return replace(spec, actor=Path(run) / ActorCritic.artifact, sae=record_sae(run, record),
                       latents=[int(j) for j in record["latents"]],
                       latents_option=f"--run {run}", policy=str(record["policy"]),
                       splice=str(record.get("splice", "reconstruction")),
                       action_repeat=int(record.get("action_repeat", 1)),
                       fade=fade_from_record(record, path))
    except (KeyError, TypeError, ValueError) as exc:
        raise ClaeError(f"{path}: bad or missing field ({exc!r})") from exc


def build_method(spec: MethodSpec, behavior: Behavior, device: str = "cpu",
                 sweep: SweepSettings | None = None) -> tuple[SteeringMethod, dict[str, Any]]:
    """The method and its record (settings, and the sweep when one chose a constant)."""
    from clae_sdk.intervention import policy_intervention_point
    from clae_sdk.policies.loading import load_policy_spec
    from clae_sdk.steering.methods import BaseMethod

    if spec.method not in METHODS:
        raise UnknownNameError("method", spec.method, list(METHODS))
    if spec.method in TRAINED_POLICIES and not Path(spec.policy).is_dir():
        raise ClaeError(f"--method {spec.method} needs --steer-run DIR (a {spec.method} "
                        "training run) or --policy DIR (the policy it trained)")
    policy = load_policy_spec(spec.policy, device)
    point_name, point = policy_intervention_point(spec.policy)
    record: dict[str, Any] = {"policy": spec.policy, "point": point_name}
    if spec.method == "base":
        return BaseMethod(policy), record
    if spec.method in TRAINED_POLICIES:
        return BaseMethod(policy), record
    if spec.method == "sae":
        from clae_sdk.sae.io import load_sae
        from clae_sdk.steering.methods import sae_splice_method

        if spec.sae is None:
            raise ClaeError("--method sae needs --sae DIR")
        method = sae_splice_method(policy, point, load_sae(spec.sae, device))
        return method, {**record, "sae": str(spec.sae), **method.config()}
    if spec.method in CLOSED_LOOP_EDITS:
        method = _closed_loop(spec, policy, point, behavior, device)
        return method, {**record, **method.config()}
    from clae_sdk.steering.sweep import sweep_alpha, sweep_eta

    if spec.method == "fixed-scalar":
        make, value, sweeper = _fixed_scalar(spec, policy, point, device), spec.alpha, sweep_alpha
    else:
        make, value, sweeper = _linear_probe(spec, policy, point, device), spec.eta, sweep_eta
    if value is not None:
        method = make(value)
        return method, {**record, **method.config()}
    result = sweeper(make, behavior, BaseMethod(policy), device=device,
                     **asdict(sweep or SweepSettings()))
    method = make(result.chosen)
    return method, {**record, **method.config(), "sweep": result.as_dict()}


def evaluate_spec(spec: MethodSpec, behavior: Behavior, episodes: int, seed: int,
                  batch: int = DEFAULT_BATCH, scenario: str | None = None, device: str = "cpu",
                  episode_seconds: float = 15.0, num_drones: int = 8,
                  sweep_episodes: int = SWEEP_EPISODES, progress: bool = True,
                  telemetry: Any = None) -> dict[str, Any]:
    """Build ``spec``'s method (a missing ``alpha`` / ``eta`` swept on ``sweep_episodes``
    episodes of the worlds of ``seed + 1``), evaluate it on ``episodes`` deterministic
    episodes and return its result object (:func:`~clae_sdk.steering.table.method_result`,
    what ``clae eval --behavior --out`` writes)."""
    from clae_sdk.steering.evaluate import evaluate_method
    from clae_sdk.steering.table import method_result

    scenario = scenario or behavior.scenario
    sweep = SweepSettings.beside(seed, sweep_episodes, batch, scenario, num_drones,
                                 episode_seconds, progress)
    method, record = build_method(spec, behavior, device, sweep)
    metrics = evaluate_method(method, behavior, episodes, seed=seed, batch=batch,
                              scenario=scenario, device=device, progress=progress,
                              num_drones=num_drones, episode_seconds=episode_seconds,
                              telemetry=telemetry)
    return method_result(spec.method, behavior.name, scenario, seed, metrics, record)


def _sae_and_latents(spec: MethodSpec, device: str):
    from clae_sdk.sae.io import load_sae

    if spec.sae is None or not spec.latents:
        raise ClaeError(f"--method {spec.method} needs --sae DIR and --latents 1,2,3 or "
                        "--probe FILE" + (" (or --run DIR)" if spec.method in CLOSED_LOOP_EDITS
                                          else ""))
    sae = load_sae(spec.sae, device)
    check_latents(spec.latents, sae.d_sae, spec.latents_option)
    return sae, list(spec.latents)


def _closed_loop(spec: MethodSpec, policy, point, behavior: Behavior, device: str):
    from clae_sdk.edits import EditTarget
    from clae_sdk.plugins import get_registry
    from clae_sdk.steering.checkpoint import load_actor
    from clae_sdk.steering.methods import ClosedLoopMethod

    if spec.actor is None:
        raise ClaeError(f"--method {spec.method} needs --actor DIR (a trained steering policy) "
                        "or --run DIR (a 'clae steer train' output)")
    sae, latents = _sae_and_latents(spec, device)
    form = get_registry().get("edit_forms", CLOSED_LOOP_EDITS[spec.method])
    actor = load_actor(spec.actor, device)
    return ClosedLoopMethod(spec.method, actor, policy, point, form,
                            EditTarget(sae, latents, spec.splice), behavior, device,
                            settings={"actor": str(spec.actor), "sae": str(spec.sae)},
                            action_repeat=spec.action_repeat, fade=spec.fade)


def _fixed_scalar(spec: MethodSpec, policy, point, device: str
                  ) -> Callable[[float], SteeringMethod]:
    """``alpha -> x + alpha d_j`` with ``j`` the first latent."""
    from clae_sdk.steering.methods import fixed_scalar_method

    sae, latents = _sae_and_latents(spec, device)
    return lambda alpha: fixed_scalar_method(policy, point, sae, latents[0], alpha)


def _linear_probe(spec: MethodSpec, policy, point, device: str
                  ) -> Callable[[float], SteeringMethod]:
    """``eta -> x + clip_eta(u_t)`` with the saved probe, or one fitted and saved now."""
    from clae_sdk.dataset import ActivationDataset
    from clae_sdk.linear_probe import LinearProbe, fit_dataset_probe
    from clae_sdk.steering.methods import LinearProbeMethod

    if spec.linear_probe is None:
        raise ClaeError("--method linear-probe needs --linear-probe DIR (a saved probe, or "
                        "where to save the one fitted with --activations F)")
    if spec.activations is not None:
        probe = fit_dataset_probe(ActivationDataset.load(spec.activations), spec.probe_target,
                                  spec.ridge)
        probe.save(spec.linear_probe)
    else:
        probe = LinearProbe.load(spec.linear_probe)
    probe = probe.to(device)
    settings = {"linear_probe": str(spec.linear_probe)}
    return lambda eta: LinearProbeMethod(policy, point, probe, eta, settings)
