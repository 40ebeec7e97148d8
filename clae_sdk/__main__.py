"""``python -m clae_sdk`` runs the CLI."""

from clae_sdk.cli import run

run()
