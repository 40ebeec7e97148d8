"""Run files: one TOML file composes a whole experiment (collect -> SAE -> probe -> steer
-> eval), checked before any work starts; see docs/runs.md."""

from clae_sdk.runfile.config import RunConfig
from clae_sdk.runfile.load import build_run_config, load_run_config
from clae_sdk.runfile.render import config_toml

__all__ = ["RunConfig", "build_run_config", "config_toml", "load_run_config"]
