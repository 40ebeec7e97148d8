"""``clae hw scan``: the Crazyflies cflib's drivers find (Crazyradio channels, USB, and the
software swarm's UDP ports 19850-19859 on ``SCAN_ADDRESS``)."""

from __future__ import annotations

import os


def scan(udp_address: str | None = None, radio_address: int | None = None) -> list[str]:
    """The URIs ``cflib.crtp.scan_interfaces`` finds. ``udp_address`` is the host the UDP
    driver probes (cflib reads it from ``SCAN_ADDRESS``); ``radio_address`` the 5-byte radio
    address to scan for (``None``: the default E7E7E7E7E7)."""
    import cflib.crtp

    from clae_hw.bridge.link import init_drivers

    init_drivers()
    previous = os.environ.get("SCAN_ADDRESS")
    if udp_address is not None:
        os.environ["SCAN_ADDRESS"] = udp_address
    try:
        return [uri for uri, _ in cflib.crtp.scan_interfaces(radio_address)]
    finally:
        if udp_address is not None:
            if previous is None:
                os.environ.pop("SCAN_ADDRESS", None)
            else:
                os.environ["SCAN_ADDRESS"] = previous
