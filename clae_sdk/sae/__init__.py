"""Sparse autoencoder bases, training, metrics and files."""

from clae_sdk.sae.base import SAEBasis, SAEConfig
from clae_sdk.sae.io import load_sae, save_sae
from clae_sdk.sae.standard import StandardSAE, StandardSAEConfig
from clae_sdk.sae.training import SAETrainConfig, train_sae

__all__ = [
    "SAEBasis",
    "SAEConfig",
    "SAETrainConfig",
    "StandardSAE",
    "StandardSAEConfig",
    "load_sae",
    "save_sae",
    "train_sae",
]
