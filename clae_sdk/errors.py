"""Errors the SDK raises for bad user input; the CLI prints them as one line."""

from __future__ import annotations

import os

PLUGIN_FILTER = "CLAE_PLUGINS"
"""the environment variable naming the only plugins (entry points or distributions) to load"""


def plugin_filter_note() -> str:
    """``" (CLAE_PLUGINS='...' limits which plugins load)"`` when the filter is set, else ``""``."""
    value = os.environ.get(PLUGIN_FILTER)
    return "" if value is None else f" ({PLUGIN_FILTER}={value!r} limits which plugins load)"


class ClaeError(Exception):
    """A user-facing error: bad input, a bad file, a missing artifact."""


class UnknownNameError(ClaeError, KeyError):
    """A name that is not registered; the message lists what is available."""

    def __init__(self, what: str, name: str, available: list[str]):
        self.what, self.name, self.available = what, name, available
        listed = ", ".join(available) if available else "(none registered)"
        super().__init__(f"unknown {what} {name!r}; available: {listed}{plugin_filter_note()}")

    def __str__(self) -> str:
        return self.args[0]


class RunFileError(ClaeError):
    """A bad run file (``clae run``): the message names the file and the ``section.field``."""

    def __init__(self, file: str, key: str, message: str):
        self.file, self.key = file, key
        super().__init__(f"{file}: {key}: {message}")
