"""Registers the baseline edit forms: ``fixed_scalar`` (``x' = x + alpha d_j``)."""

from clae_baselines.fixed_scalar import FixedScalarEdit
from clae_sdk.hookspecs import hookimpl

__all__ = ["FixedScalarEdit", "clae_register_edit_forms"]


@hookimpl
def clae_register_edit_forms(register):
    register(name="fixed_scalar", item=FixedScalarEdit(),
             description="x' = x + alpha d_j along a unit SAE decoder direction (no params)")
