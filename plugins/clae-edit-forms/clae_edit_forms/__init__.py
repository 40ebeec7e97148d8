"""Registers the affine and multiplicative latent edit forms."""

from clae_sdk.edits import AffineEdit, MultiplicativeEdit
from clae_sdk.hookspecs import hookimpl


@hookimpl
def clae_register_edit_forms(register):
    register(name="affine", item=AffineEdit(), description="l'_j = m_j l_j + c_j on S")
    register(name="multiplicative", item=MultiplicativeEdit(), description="l'_j = m_j l_j on S")
