"""Builders shared by tests."""

import torch


def planted_dictionary(d_in=30, n_dirs=32, n=20000, active=3, seed=0):
    """Activations built from a known sparse dictionary: ``x = codes @ D + bias``."""
    g = torch.Generator().manual_seed(seed)
    directions = torch.randn(n_dirs, d_in, generator=g)
    directions /= directions.norm(dim=1, keepdim=True)
    codes = torch.zeros(n, n_dirs)
    idx = torch.stack([torch.randperm(n_dirs, generator=g)[:active] for _ in range(n)])
    mags = 1.0 + 2.0 * torch.rand(n, active, generator=g)
    codes.scatter_(1, idx, mags)
    bias = 0.3 * torch.randn(d_in, generator=g)
    return codes @ directions + bias, directions, codes


def fused_sae(d_sae=60, steps=150, seed=0):
    """A small standard SAE trained briefly on the shipped base policy's fused activations."""
    from clae_sdk.collect import CollectConfig, collect_activations
    from clae_sdk.sae import SAETrainConfig, StandardSAE, StandardSAEConfig, train_sae

    data = collect_activations(CollectConfig(steps=60, envs=4, seed=seed), progress=False)
    torch.manual_seed(seed)
    sae = StandardSAE(StandardSAEConfig(d_in=data.activations.shape[-1], d_sae=d_sae))
    train_sae(sae, data.activations, SAETrainConfig(steps=steps, batch_size=256,
                                                    l1_warm_up_steps=50, seed=seed),
              progress=False)
    return sae


def identity_actor(obs_dim, num_latents, head="beta"):
    """A steering actor whose deterministic action is the affine identity ``m = 1, c = 0``
    exactly: zero head weights give the Beta mean 0.5, the middle of a box centred on it."""
    from clae_sdk.steering import ActorCritic

    k = num_latents
    actor = ActorCritic(obs_dim, torch.tensor([0.5] * k + [-0.1] * k),
                        torch.tensor([1.5] * k + [0.1] * k), head)
    with torch.no_grad():
        for p in actor.head.parameters():
            p.zero_()
    return actor
