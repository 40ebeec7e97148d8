"""examples/latent_effect.py: how far a held offset of each latent moves the velocity."""

import runpy
from pathlib import Path

import torch

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "latent_effect.py"
SAE = ROOT / "clae_sdk" / "artifacts" / "velocity" / "clae" / "sae"


def test_a_held_offset_moves_the_velocity_and_latents_differ_in_reach() -> None:
    latent_effect = runpy.run_path(str(EXAMPLE))["latent_effect"]
    # latent 101 moves the base policy far more than probe latent 52 (docs/results.md)
    effect = latent_effect(SAE, [101, 52], starts=(20,), hold=4, envs=2)
    assert effect.shape == (2, 3) and bool(torch.isfinite(effect).all())
    assert float(effect[1, :2].sum()) > 0.005  # even the weaker one moves the robots
    assert float(effect[0, :2].sum()) > 2 * float(effect[1, :2].sum())
