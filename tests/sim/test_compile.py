"""``compile=True``: same physics as eager, and a clean fallback when compiling fails."""

import pytest
import torch

from clae_sdk.sim.core import Simulator


def run(sim: Simulator, steps: int = 5) -> torch.Tensor:
    gen = torch.Generator().manual_seed(0)
    for _ in range(steps):
        obs, _ = sim.step(2 * torch.rand(2, 4, 4, generator=gen) - 1)
    return obs


def test_compiled_step_matches_eager():
    eager = run(Simulator(2, 4, "o_random", noise=False, seed=1))
    compiled = Simulator(2, 4, "o_random", noise=False, seed=1, compile=True)
    assert torch.allclose(run(compiled), eager, atol=1e-4)
    assert compiled._compiled


def test_compile_failure_falls_back_to_eager(monkeypatch):
    def broken(fn, **kwargs):
        def fail(*args):
            raise RuntimeError("no C compiler")
        return fail

    monkeypatch.setattr(torch, "compile", broken)
    sim = Simulator(2, 4, "o_random", noise=False, seed=1, compile=True)
    with pytest.warns(RuntimeWarning, match="no C compiler"):
        obs = run(sim)
    assert not sim._compiled
    assert torch.equal(obs, run(Simulator(2, 4, "o_random", noise=False, seed=1)))
