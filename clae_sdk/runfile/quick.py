"""``--quick``: every budget of a run divided by ``QUICK_FACTOR``, for tests and smoke runs.

Budgets (``QUICK_FLOORS``: collected steps, SAE steps, PPO agent-steps, evaluation,
sweep and candidate-selection episodes) are divided by ``QUICK_FACTOR`` = 10,000 and kept
at least at their floor; PPO's ``total_steps`` is kept at least one batch. Sizes that a
tiny budget cannot fill are capped (``QUICK_CAPS``: envs, rollout length, minibatches,
epochs, batch sizes, episode lengths, warm-start and distillation episodes), so the scaled
run still makes whole PPO batches and short episodes.
Everything else (d_sae, k, the methods) is left as it is.
"""

from __future__ import annotations

from typing import Any

QUICK_FACTOR = 10_000
QUICK_FLOORS: dict[str, dict[str, int]] = {
    "collect": {"steps": 20},
    "sae": {"steps": 10},
    "steer": {"total_steps": 1, "select_episodes": 1},
    "eval": {"episodes": 1, "sweep_episodes": 1},
}
QUICK_CAPS: dict[str, dict[str, float]] = {
    "collect": {"envs": 2, "episode_seconds": 1.0},
    "sae": {"batch_size": 256, "l1_warm_up_steps": 5},
    "steer": {"num_envs": 2, "num_steps": 8, "num_minibatches": 4, "update_epochs": 2,
              "episode_seconds": 1.0, "warm_start_episodes": 1, "distill_episodes": 1},
    "eval": {"batch": 2, "episode_seconds": 0.5},
}


def apply_quick(values: dict[str, dict[str, Any]]) -> None:
    """Scale the field values of every section (``{section: {field: value}}``) in place."""
    for section, caps in QUICK_CAPS.items():
        for name, cap in caps.items():
            values[section][name] = type(values[section][name])(min(values[section][name], cap))
    for section, floors in QUICK_FLOORS.items():
        for name, floor in floors.items():
            values[section][name] = max(floor, values[section][name] // QUICK_FACTOR)
    steer = values["steer"]
    batch = steer["num_steps"] * steer["num_envs"] * steer["num_drones"]
    steer["total_steps"] = max(steer["total_steps"], batch)
