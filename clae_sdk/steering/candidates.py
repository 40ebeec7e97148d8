"""Training several steering policies from consecutive seeds and keeping the best one.

Policies trained with the same settings from different seeds can differ by more than the
settings do (a warm start through the simulator follows whatever its first episodes
show). With ``candidates = N > 1`` the steer stage trains ``N`` policies, seeds ``seed``
to ``seed + N - 1`` (the first is the policy a single run trains), each into
``steer/candidates/seed_<s>/``, and keeps one. The choice is a sweep over the seed
(:func:`~clae_sdk.steering.sweep.sweep_parameter`): every candidate and the base policy are
evaluated on ``select_episodes`` episodes of the sweep worlds (the evaluation seed + 1,
never the worlds a table reports), and the chosen one has the best behavior metric among
those whose collision-free rate is at most 1 percentage point and whose success rate at
most ``SR_TOLERANCE`` below the base policy's there (the issues' acceptance limits); with
none within both, the one closest to them. The chosen candidate's files are copied into
``steer/`` (so evaluation and shipping read it as a single run's), and
``steer/selection.json`` records every candidate's metrics and the choice.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

from clae_sdk.atomic import atomic_dir, atomic_write_text
from clae_sdk.behavior import Behavior
from clae_sdk.steering.method_specs import MethodSpec, SweepSettings, build_method, spec_from_run
from clae_sdk.steering.sweep import SR_TOLERANCE, SWEEP_EPISODES, SweepResult, sweep_parameter

CANDIDATES_DIR = "candidates"
SELECTION_FILE = "selection.json"


@dataclass
class CandidateConfig:
    """How many steering policies the steer stage trains, and how it picks one."""

    candidates: int = 1
    """policies trained from seeds seed .. seed + N - 1; the best on the sweep worlds is
    kept (``candidates.py``; 1: a single policy)"""
    select_episodes: int = SWEEP_EPISODES
    """sweep-world episodes each candidate is evaluated on to choose one"""


def candidate_dir(steer: Path, seed: int) -> Path:
    """Where the candidate of ``seed`` is trained."""
    return Path(steer) / CANDIDATES_DIR / f"seed_{seed}"


def select_candidate(steer: Path, method: str, seeds: list[int], behavior: Behavior,
                     policy: str, sweep: SweepSettings, device: str = "cpu") -> SweepResult:
    """Evaluate the candidates of ``seeds`` (trained in :func:`candidate_dir`) and the base
    policy on the sweep worlds and budget of ``sweep`` and choose one (module doc)."""

    def make(value: float):
        spec = spec_from_run(MethodSpec(method=method, policy=policy),
                             candidate_dir(steer, int(value)), behavior.name)
        return build_method(spec, behavior, device)[0]

    base, _ = build_method(MethodSpec(method="base", policy=policy), behavior, device)
    return sweep_parameter(make, "seed", [float(s) for s in seeds], behavior, base,
                           sr_tolerance=SR_TOLERANCE, device=device, **asdict(sweep))


def keep_candidate(steer: Path, result: SweepResult, marker: str) -> Path:
    """Copy the chosen candidate's files into ``steer`` (the ``marker`` directory last, in
    one rename) and write ``steer/selection.json``; returns the chosen candidate's dir."""
    steer = Path(steer)
    chosen = candidate_dir(steer, int(result.chosen))
    atomic_write_text(steer / SELECTION_FILE, json.dumps(
        {**result.as_dict(), "chosen_dir": str(chosen.relative_to(steer))}, indent=2) + "\n")
    for item in sorted(chosen.iterdir()):
        if item.name == marker:
            continue
        target = steer / item.name
        if item.is_dir():
            atomic_dir(target, _copy_tree(item))
        else:
            shutil.copy2(item, target)
    atomic_dir(steer / marker, _copy_tree(chosen / marker))
    return chosen


def _copy_tree(source: Path) -> Callable[[Path], None]:
    return lambda tmp: shutil.copytree(source, tmp, dirs_exist_ok=True)
