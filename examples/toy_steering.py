"""Toy CLAE run: steer a small frozen attention policy by editing its fused activation.

1. a frozen attention navigation network (random weights, seed 0) stands in for a policy;
2. its 30-d fused activation is recorded on synthetic observation trajectories;
3. a standard SAE is trained on those activations;
4. probing selects the latents that track the policy's collective thrust;
5. an affine edit on those latents (gains in [0.5, 10], offsets in [-0.1, 0.1]) is tuned
   by gradient steps so the steered policy climbs (more collective thrust), weights frozen.

Run: ``python examples/toy_steering.py`` (about a minute on two cores).
"""

from __future__ import annotations

import torch
from rich.console import Console
from rich.table import Table

from clae_sdk.edits import AffineEdit, EditTarget
from clae_sdk.intervention import InterventionPoint
from clae_sdk.policies.attention import AttentionNavPolicy
from clae_sdk.policies.base import freeze
from clae_sdk.probe import probe
from clae_sdk.sae import SAETrainConfig, StandardSAE, StandardSAEConfig, train_sae
from clae_sdk.sae.metrics import explained_variance, l0, spliced_action_error


def observation_trajectories(n_traj: int, steps: int, gen: torch.Generator) -> torch.Tensor:
    """Smooth random walks in observation space, ``n_traj x steps x 40``."""
    start = torch.randn(n_traj, 1, 40, generator=gen)
    walk = 0.05 * torch.randn(n_traj, steps, 40, generator=gen).cumsum(1)
    return start + walk


def collective_thrust(actions: torch.Tensor) -> torch.Tensor:
    return actions.mean(-1)


def main() -> None:
    console = Console()
    gen = torch.Generator().manual_seed(0)
    torch.manual_seed(0)
    policy = freeze(AttentionNavPolicy())
    point = InterventionPoint("fused")

    obs = observation_trajectories(200, 50, gen)
    traj_ids = torch.arange(200).repeat_interleave(50)
    acts = point.read(policy, obs).reshape(-1, 30)
    thrust = collective_thrust(policy(obs)).reshape(-1)
    console.print(f"recorded {acts.shape[0]} fused activations ({acts.shape[1]}-d)")

    sae = StandardSAE(StandardSAEConfig(d_in=30, d_sae=90, l1_coefficient=5e-2))
    train_sae(sae, acts, SAETrainConfig(steps=2000, batch_size=512, lr=3e-3))
    for p in sae.parameters():
        p.requires_grad_(False)

    with torch.no_grad():
        result = probe(sae.encode(acts), {"collective_thrust": thrust}, traj_ids, k=4)
    console.print(f"probe selected latents {result.selected} "
                  f"(scores {[round(result.scores[j], 3) for j in result.selected]})")

    form = AffineEdit()
    target = EditTarget(sae, result.selected)
    low, high = form.bounds(len(result.selected))
    raw = torch.zeros(len(low), requires_grad=True)  # unit-box parameters of the edit
    opt = torch.optim.Adam([raw], lr=0.05)
    test_obs = observation_trajectories(50, 50, gen)
    for _ in range(150):
        params = low + torch.sigmoid(raw) * (high - low)

        def edit(x, p=params):
            return form.apply(x, p.expand(*x.shape[:-1], -1), target).x

        steered = point.run(policy, edit, obs)
        loss = -collective_thrust(steered).mean()
        opt.zero_grad()
        loss.backward()
        opt.step()

    with torch.no_grad():
        params = low + torch.sigmoid(raw) * (high - low)
        identity = form.identity(len(result.selected))
        def run_with(p, splice="reconstruction"):
            tgt = EditTarget(sae, result.selected, splice=splice)
            return point.run(policy, lambda x: form.apply(x, p.expand(*x.shape[:-1], -1),
                                                          tgt).x, test_obs)
        base = collective_thrust(policy(test_obs)).mean()
        recon = collective_thrust(run_with(identity)).mean()
        steered = collective_thrust(run_with(params)).mean()
        exact = torch.equal(run_with(identity, "error_preserving"), policy(test_obs))

    table = Table(title="toy CLAE steering (held-out observations)")
    table.add_column("quantity")
    table.add_column("value", justify="right")
    table.add_row("SAE explained variance", f"{explained_variance(sae, acts):.4f}")
    table.add_row("SAE L0 (of 90 latents)", f"{l0(sae, acts):.2f}")
    spliced = spliced_action_error(sae, policy, point, obs)
    table.add_row("action MSE with SAE spliced in", f"{spliced:.2e}")
    table.add_row("collective thrust, base policy", f"{base:+.4f}")
    table.add_row("collective thrust, SAE reconstruction (m=1, c=0)", f"{recon:+.4f}")
    table.add_row("collective thrust, CLAE-steered", f"{steered:+.4f}")
    table.add_row("error-preserving splice, no edit == base policy", str(exact))
    table.add_row("edit gains", ", ".join(f"{v:.2f}" for v in params[: len(result.selected)]))
    table.add_row("edit offsets", ", ".join(f"{v:+.3f}" for v in params[len(result.selected):]))
    console.print(table)


if __name__ == "__main__":
    main()
