"""A 1000-episode evaluation split into blocks across the cluster's two nodes has the
numbers of one process to every digit (episodes of 0.5 s, the quick runs' length, in
batches of 100: ten simulator batches)."""

from __future__ import annotations

import pytest

pytest.importorskip("ray")

EPISODES, BATCH, SECONDS = 1000, 100, 0.5


@pytest.mark.parametrize("method", ["base", "clae"])
def test_a_sharded_1000_episode_evaluation_equals_one_process(cluster, baseline, method):
    import ray

    from clae_sdk.device import torch_threads
    from clae_sdk.plugins import get_registry
    from clae_sdk.runfile.ray_engine import ray_map
    from clae_sdk.runfile.shard import EvalSettings, episode_blocks, evaluate_sharded
    from clae_sdk.steering.evaluate import evaluate_method
    from clae_sdk.steering.method_specs import MethodSpec, build_method, spec_from_run

    behavior = get_registry().get("behaviors", "velocity")
    spec = MethodSpec(method=method, policy="base")
    if method == "clae":
        spec = spec_from_run(spec, baseline / "clae" / "steer", "velocity")
    settings = EvalSettings(episodes=EPISODES, batch=BATCH, episode_seconds=SECONDS)
    with torch_threads(1):
        one = evaluate_method(build_method(spec, behavior, "cpu")[0], behavior, EPISODES,
                              batch=BATCH, episode_seconds=SECONDS, progress=False)
    assert [len(r) for r in episode_blocks(settings, 50, 2)] == [6, 4]  # whole step blocks
    ray.init(address=cluster.address, include_dashboard=False)
    try:
        for blocks in (2, 3):
            sharded = evaluate_sharded(spec, behavior, settings, blocks, ray_map)
            assert sharded["episodes"] == EPISODES
            assert list(sharded) == list(one)
            assert {k: repr(v) for k, v in sharded.items()} == {
                k: repr(v) for k, v in one.items()}  # every digit (and nan as nan)
    finally:
        ray.shutdown()
