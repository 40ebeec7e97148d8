"""Registers the TopK SAE basis."""

from clae_sae_topk.topk import TopKSAE, TopKSAEConfig
from clae_sdk.hookspecs import hookimpl

__all__ = ["TopKSAE", "TopKSAEConfig"]


@hookimpl
def clae_register_sae_bases(register):
    register(name=TopKSAE.architecture, item=TopKSAE, description="k largest latents per input")
