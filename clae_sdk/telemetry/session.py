"""Opening zenoh sessions for telemetry: peer mode by default, no router needed.

Without options a session is a zenoh peer that finds others by multicast scouting. A zenoh
config file (``--zenoh-config``) is read first; explicit ``--connect``/``--listen``
endpoints and ``--no-scouting`` override it. Every problem with the options becomes one
:class:`ClaeError` line naming the file or option.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from clae_sdk.errors import ClaeError

_ENDPOINT = re.compile(r"^[A-Za-z0-9+\-]+/\S+$")


@dataclass
class ZenohOptions:
    """How to join the zenoh network.

    ``config_file``: a zenoh JSON5 config; ``connect``/``listen``: endpoints such as
    ``tcp/127.0.0.1:7447`` (port 0 picks a free port); ``scouting=False`` turns off
    multicast and gossip discovery; ``mode``: ``peer`` (default), ``client`` or ``router``;
    ``adminspace=True`` turns on zenoh's admin space, read-only, so that
    :func:`listening_endpoints` can read the locators the session really listens on (also
    done for any ``:0`` listen endpoint; other sessions can then read it too).
    """

    config_file: Path | None = None
    connect: list[str] = field(default_factory=list)
    listen: list[str] = field(default_factory=list)
    scouting: bool = True
    mode: str | None = None
    adminspace: bool = False

    def to_config(self) -> zenoh.Config:
        """The zenoh ``Config`` these options describe; ``ClaeError`` if they are bad."""
        config = self._base_config()
        if self.mode is not None:
            _insert(config, "mode", self.mode, "--zenoh-mode")
        elif self.config_file is None:
            _insert(config, "mode", "peer", "--zenoh-mode")
        for option, endpoints in (("--connect", self.connect), ("--listen", self.listen)):
            for endpoint in endpoints:
                if not _ENDPOINT.match(endpoint):
                    raise ClaeError(f"{option} {endpoint!r}: expected PROTOCOL/ADDRESS, "
                                    "e.g. tcp/127.0.0.1:7447")
        if self.connect:
            _insert(config, "connect/endpoints", self.connect, "--connect")
        if self.listen:
            _insert(config, "listen/endpoints", self.listen, "--listen")
        if self.adminspace or any(endpoint.endswith(":0") for endpoint in self.listen):
            _insert(config, "adminspace/enabled", True, "--listen")  # to read the locators
            _insert(config, "adminspace/permissions", {"read": True, "write": False}, "--listen")
        if not self.scouting:
            _insert(config, "scouting/multicast/enabled", False, "--no-scouting")
            _insert(config, "scouting/gossip/enabled", False, "--no-scouting")
        return config

    def _base_config(self) -> zenoh.Config:
        if self.config_file is None:
            return zenoh.Config()
        path = Path(self.config_file)
        if not path.is_file():
            raise ClaeError(f"--zenoh-config {path}: no such file")
        try:
            return zenoh.Config.from_file(str(path))
        except Exception as exc:  # zenoh raises ZError with a long multi-part message
            raise ClaeError(f"--zenoh-config {path}: not a valid zenoh config "
                            f"({_short(exc)})") from None

    def open(self) -> zenoh.Session:
        """Open a zenoh session; ``ClaeError`` naming the option if that fails."""
        config = self.to_config()
        try:
            return zenoh.open(config)
        except Exception as exc:
            named = " ".join([*(f"--connect {e}" for e in self.connect),
                              *(f"--listen {e}" for e in self.listen)])
            where = named or (f"--zenoh-config {self.config_file}" if self.config_file
                              else "zenoh")
            raise ClaeError(f"{where}: cannot open a zenoh session ({_short(exc)})") from None


def loopback_options(listen: list[str] | None = None,
                     connect: list[str] | None = None) -> ZenohOptions:
    """Peer options for tests and benchmarks: explicit endpoints only, scouting off."""
    return ZenohOptions(listen=list(listen or []), connect=list(connect or []), scouting=False)


def listening_endpoints(session: zenoh.Session) -> list[str]:
    """The endpoints a session actually listens on: its locators, with port 0 resolved and
    an unspecified address (``tcp/[::]:7447``) expanded to each interface. Needs the admin
    space (``ZenohOptions(adminspace=True)``, or a ``:0`` listen endpoint); ``[]`` without
    it or when the session listens on nothing."""
    for mode in ("peer", "router", "client"):
        for reply in session.get(f"@/{session.zid()}/{mode}", timeout=2.0):
            if reply.ok is not None:
                return list(json.loads(reply.ok.payload.to_string()).get("locators", []))
    return []


def _insert(config: zenoh.Config, path: str, value: object, option: str) -> None:
    try:
        config.insert_json5(path, json.dumps(value))
    except Exception as exc:
        raise ClaeError(f"{option} {value if isinstance(value, str) else json.dumps(value)}: "
                        f"{_short(exc)}") from None


def _short(exc: Exception) -> str:
    """The human part of a zenoh error (drop the Rust source locations and wrapping)."""
    text = str(exc)
    quoted = re.search(r'msg: "(.*?)"', text)
    if quoted:
        text = quoted.group(1)
    text = re.split(r" at (?:/|src/)\S*", text)[0]
    return " ".join(text.split()) or type(exc).__name__
