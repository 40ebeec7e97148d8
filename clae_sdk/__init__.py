"""CLAE SDK: steer a frozen robot policy by editing one intermediate activation."""

__version__ = "0.1.0"
