"""Bundles for the firmware tests: the shipped ones, and random ones built in a test."""

from __future__ import annotations

import json
from pathlib import Path

import torch

from clae_sdk.export.limits import BEHAVIORS
from clae_sdk.policies.checkpoint import SHIPPED_DIR
from clae_sdk.runfile.load import read_toml
from clae_sdk.runfile.reproduce import RUNS_DIR

ARTIFACTS = SHIPPED_DIR.parent


def shipped_steering_bundles(root: Path = ARTIFACTS) -> list[Path]:
    """Every bundle directory under ``root`` (``clae_sdk/artifacts/``) with a steering
    policy: the parent of every ``steer/actor`` directory, at any depth."""
    return sorted(p.parent.parent for p in root.rglob("actor")
                  if p.is_dir() and p.parent.name == "steer")


def bundle_behavior(bundle: Path) -> str:
    """The behavior a bundle's steering policy was trained for (steer_config.json)."""
    return json.loads((bundle / "steer" / "steer_config.json").read_text())["behavior"]


# the shipped velocity bundles' shapes (clae_sdk/artifacts/runs/velocity/*.toml): k = 32
# latents of a 30 -> 120 SAE, error-preserving splice, the actor's width and the steps it
# acts every as the velocity run file says
VELOCITY_STEER = read_toml(RUNS_DIR / "velocity" / "clae.toml")["steer"]
LAYOUT_LATENTS = (3, 11, 20, 33, 41, 47, 52, 58, 64, 71, 77, 84, 90, 97, 105, 113,
                  0, 7, 15, 26, 30, 37, 44, 55, 61, 68, 74, 81, 87, 94, 101, 118)
# 8 latents: the count the formation and stealth bundles edited before they edited 16 and
# 32 (the shipped ones run as SHIPPED below)
LAYOUT_LATENTS_8 = LAYOUT_LATENTS[:8]
LAYOUT = {  # name -> (directory under the artifacts root, random_bundle's arguments)
    "layout-velocity-clae": ("velocity/clae", {"seed": 4}),
    "layout-velocity-multiplicative": ("velocity/multiplicative", {
        "edit": "multiplicative", "sae_from": "../../clae/sae", "seed": 5}),
}


def shipped_layout(root: Path) -> dict[str, Path]:
    """The shipped velocity bundles' layout with random weights of their shapes, under
    ``root`` as under ``clae_sdk/artifacts/``: ``velocity/clae`` (sae/, probe.json, steer/
    with ``"sae": "../sae"``) and ``velocity/multiplicative`` (no SAE of its own: its
    steer_config.json names ``../../clae/sae``, relative to its steer/ directory). SAEs
    that reconstruct exactly and actors near the identity edit (closed loops without
    contacts)."""
    paths = {}
    for name, (relative, args) in LAYOUT.items():  # clae first: it holds the shared SAE
        args = {"sae_from": "../sae", **args}
        paths[name] = random_bundle(root / relative, latents=LAYOUT_LATENTS,
                                    splice="error_preserving",
                                    action_repeat=VELOCITY_STEER["action_repeat"],
                                    hidden=VELOCITY_STEER["hidden"],
                                    near_identity=True, **args)
    return paths


# the bundles every test runs over, by name: shipped ones, then random ones (random_bundle's
# arguments) that exercise each edit form, splice and head before a steering policy ships
RANDOM = {
    "random-affine-beta": {},
    "random-multiplicative-tanh-errpres": {"edit": "multiplicative", "head": "gaussian_tanh",
                                           "splice": "error_preserving",
                                           "latents": (3, 50, 101), "seed": 1},
    "random-affine-gaussian": {"head": "gaussian", "latents": (0, 7), "d_sae": 64, "seed": 2},
    "random-near-identity": {"near_identity": True, "latents": (3, 20, 33, 47), "seed": 3},
    # the formation (25-value head) and stealth (18) behaviors: the shipped layout, near the
    # identity edit (their closed-loop episodes before a bundle of theirs ships), and random
    # edits of other forms and heads
    "random-formation-errpres": {"behavior": "formation", "latents": LAYOUT_LATENTS_8,
                                 "splice": "error_preserving", "action_repeat": 10,
                                 "near_identity": True, "seed": 6},
    "random-stealth-errpres": {"behavior": "stealth", "latents": LAYOUT_LATENTS_8,
                               "splice": "error_preserving", "action_repeat": 10,
                               "near_identity": True, "seed": 7},
    "random-formation-tanh": {"behavior": "formation", "head": "gaussian_tanh",
                              "latents": (1, 17, 90), "seed": 8},
    "random-stealth-multiplicative-gaussian": {"behavior": "stealth", "edit": "multiplicative",
                                               "head": "gaussian", "latents": (5, 30, 64, 99),
                                               "splice": "error_preserving", "seed": 9},
    # the edit faded out near cylinders (steering/fade.py), wide so that many steps fade
    "random-stealth-fade": {"behavior": "stealth", "latents": (5, 30, 64, 99),
                            "splice": "error_preserving", "fade": (0.3, 1.2), "seed": 10},
}
SHIPPED = {f"shipped-{p.relative_to(ARTIFACTS).as_posix()}": p
           for p in shipped_steering_bundles()}
STEERING = list(SHIPPED) + list(LAYOUT) + list(RANDOM)
ALL = ["shipped-base_policy", *STEERING]


def _exact_sae(sae, gen: torch.Generator) -> None:
    """Latents relu(Q x) and relu(-Q x) for a random rotation Q (the rest dead): the SAE
    reconstructs x exactly, as a well-trained one nearly does."""
    q, _ = torch.linalg.qr(torch.randn(30, 30, generator=gen))
    d_sae = sae.cfg.d_sae
    enc = torch.zeros(30, d_sae)
    enc[:, :30], enc[:, 30:60] = q.T, -q.T
    dec = torch.zeros(d_sae, 30)
    dec[:30], dec[30:60] = q, -q
    sae.W_enc.copy_(enc)
    sae.W_dec.copy_(dec)
    sae.b_enc.copy_(torch.cat([torch.zeros(60), -torch.ones(d_sae - 60)]))
    sae.b_dec.zero_()


def random_bundle(root: Path, *, edit: str = "affine", head: str = "beta",
                  splice: str = "reconstruction", latents: tuple[int, ...] = (9, 13, 82, 6),
                  d_sae: int = 120, seed: int = 0, near_identity: bool = False,
                  action_repeat: int | None = None, sae_from: str | None = None,
                  behavior: str = "velocity", fade: tuple[float, float] | None = None,
                  hidden: int = 64) -> Path:
    """A run-like bundle on the shipped base policy: a random StandardSAE 30 -> d_sae and a
    random steering policy whose edits and observation norm are far from trivial, for
    ``behavior`` (its head size from clae_sdk/export/limits.py).

    ``near_identity``: an SAE that reconstructs exactly and a steering policy that starts
    at the identity edit and moves gently around it (drones fly like the base policy, so a
    closed-loop episode has no contacts to amplify float differences).
    ``action_repeat``: recorded in steer_config.json (absent: the default, 1).
    ``fade``: the edit's fade near cylinders ``(near, far)``, recorded likewise (absent:
    none). ``hidden``: the steering actor's width.
    ``sae_from``: the record's ``sae`` path (relative to steer/); the SAE is written there
    if it is ``../sae`` or missing, else it must exist already (a sibling run's)."""
    with torch.random.fork_rng():  # module initialisers draw from the global generator
        torch.manual_seed(seed)
        return _write_random_bundle(root, edit, head, splice, latents, d_sae, seed,
                                    near_identity, action_repeat, sae_from, behavior, fade,
                                    hidden)


def _write_random_bundle(root: Path, edit: str, head: str, splice: str,
                         latents: tuple[int, ...], d_sae: int, seed: int,
                         near_identity: bool, action_repeat: int | None,
                         sae_from: str | None, behavior: str,
                         fade: tuple[float, float] | None, hidden: int) -> Path:
    from clae_sdk.plugins import get
    from clae_sdk.sae import StandardSAE, StandardSAEConfig
    from clae_sdk.sae.io import save_sae
    from clae_sdk.steering import ActorCritic
    from clae_sdk.steering.checkpoint import save_actor

    gen = torch.Generator().manual_seed(seed)
    sae = StandardSAE(StandardSAEConfig(d_in=30, d_sae=d_sae))
    with torch.no_grad():
        if near_identity:
            _exact_sae(sae, gen)
        else:
            w_dec = torch.randn(d_sae, 30, generator=gen)
            sae.W_dec.copy_(w_dec / w_dec.norm(dim=1, keepdim=True))  # unit rows, as folded
            sae.W_enc.copy_(0.2 * torch.randn(30, d_sae, generator=gen))
            sae.b_enc.copy_(-0.2 + 0.1 * torch.randn(d_sae, generator=gen))
            sae.b_dec.copy_(0.1 * torch.randn(30, generator=gen))
    if sae_from is None or sae_from == "../sae":
        save_sae(sae, root / "sae")
    form = get("edit_forms", edit)
    k = len(latents)
    low, high = form.bounds(k)
    head_dim = BEHAVIORS[behavior][1]
    obs_dim = head_dim + k + form.num_params(k)
    start = form.identity(k) if near_identity else None
    actor = ActorCritic(obs_dim, low, high, head, hidden=hidden, start=start)
    with torch.no_grad():
        for p in actor.head.parameters():
            if near_identity:
                p.add_(0.15 * torch.randn(p.shape, generator=gen) if p.dim() == 2 else 0.0)
            elif p.dim() == 2:
                p.copy_(0.25 * torch.randn(p.shape, generator=gen))
            else:
                p.copy_(0.5 * torch.randn(p.shape, generator=gen))
        norm = getattr(actor, "obs_norm", None)
        if norm is not None:
            norm.mean.copy_(0.3 * torch.randn(obs_dim, generator=gen))
            norm.var.copy_(0.2 + torch.rand(obs_dim, generator=gen) * 4)
    save_actor(actor, root / "steer" / "actor")
    (root / "probe.json").write_text(json.dumps({"selected": list(latents)}))
    record = {"behavior": behavior, "edit": edit, "sae": sae_from or "/nowhere/sae",
              "latents": list(latents), "policy": "base", "point": "fused", "splice": splice,
              "obs_dim": obs_dim, "head_dim": head_dim, "num_params": form.num_params(k)}
    if action_repeat is not None:
        record["action_repeat"] = action_repeat
    if fade is not None:
        record["fade"] = list(fade)
    (root / "steer" / "steer_config.json").write_text(json.dumps(record, indent=2))
    return root
