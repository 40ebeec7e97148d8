"""Registers the identity basis (``identity``): the no-SAE ablation's raw activation edit."""

from clae_sae_identity.identity import IdentityBasis
from clae_sdk.hookspecs import hookimpl

__all__ = ["IdentityBasis"]


@hookimpl
def clae_register_sae_bases(register):
    register(name=IdentityBasis.architecture, item=IdentityBasis,
             description="no SAE: latents are the raw activation (E = D = identity)")
