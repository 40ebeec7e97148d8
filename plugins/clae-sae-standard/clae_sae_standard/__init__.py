"""Registers the standard ReLU SAE basis (L1 weighted by decoder-row norm)."""

from clae_sdk.hookspecs import hookimpl
from clae_sdk.sae.standard import StandardSAE


@hookimpl
def clae_register_sae_bases(register):
    register(name=StandardSAE.architecture, item=StandardSAE,
             description="ReLU SAE, L1 penalty weighted by decoder norm")
