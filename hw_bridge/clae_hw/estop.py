"""The emergency stop of ``clae hw stop``, with the standard library only.

``clae`` hands ``clae hw stop ...`` (not its ``--help``) to ``main`` here before it
imports the SDK (``clae_sdk.cli.run``), so the first stop packet leaves a fraction of a
second after launch even on a loaded machine; ``clae hw stop`` through typer runs the
same ``stop``. What goes to every drone at once, one *round* every ``INTERVAL`` s:

* supervisor emergency stop (port 9/1 ``[0x03]``; firmware before CRTP protocol 12: the
  localization one, port 6/1 ``[0x03]``): motors off and the drone locked until restarted;
* ``clae.enable = 0`` set by name (port 2/3, no TOC needed);
* high-level ``stop`` for all groups (port 8 ``[3, 0]``), the stop setpoint (7/0 ``[0]``),
  notify-setpoint-stop (7/1 ``[0, 0:u32]``);
* disarm (supervisor 9/1 ``[1, 0]``; legacy platform 13/0 ``[1, 0]``);
* ``udp://``: a link echo (15/0) the drone answers.

None of these is confirmed by the firmware, so the rounds repeat: at least ``ROUNDS``, and
for a drone that has not answered yet, on until ``ANSWER_WAIT`` s after the last of those.
*Reached*: for ``udp://``, a datagram came back from the drone's address (the echo or any
reply); for ``radio://``, the drone's radio acknowledged at least one stop packet (the
Crazyradio's ack). Other links (``usb://``, ...) go through cflib (``bridge/stop.py``):
sent, not checked.
"""

from __future__ import annotations

import argparse
import select
import socket
import struct
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

ROUNDS = 5           # rounds every drone gets
INTERVAL = 0.05      # s between rounds
ANSWER_WAIT = 1.0    # s after ROUNDS rounds that rounds go on for a drone that did not answer
ENABLE = ("clae.enable", 0x08)  # used when the app source cannot be read

# CRTP: header = port << 4 | channel; bits 3..2 set as cflib sets them (safelink uses them)
_RESERVED = 0x0C
_PARAM_TYPES = {0x08: "B", 0x09: "H", 0x0A: "I", 0x0B: "Q", 0x00: "b", 0x01: "h",
                0x02: "i", 0x03: "q", 0x05: "e", 0x06: "f", 0x07: "d"}
_ECHO = b"clae-hw-stop"


def _packet(port: int, channel: int, payload: bytes) -> bytes:
    return bytes(((port & 0x0F) << 4 | _RESERVED | (channel & 0x03),)) + payload


def stop_packets(enable: tuple[str, int] | None) -> list[bytes]:
    """The CRTP packets of one round (header byte and payload), in the order sent.
    ``enable``: (param name, TOC type byte) to set to 0 by name; None leaves it out."""
    packets = [_packet(9, 1, b"\x03"),                     # supervisor emergency stop
               _packet(6, 1, b"\x03")]                     # legacy (localization) e-stop
    if enable is not None:
        name, kind = enable
        group, _, item = name.partition(".")
        fmt = _PARAM_TYPES.get(kind & 0x0F)
        if fmt is not None and item:
            packets.append(_packet(2, 3, b"\x00" + group.encode() + b"\x00" + item.encode()
                                   + b"\x00" + bytes((kind & 0x0F,)) + struct.pack("<" + fmt, 0)))
    packets += [_packet(8, 0, b"\x03\x00"),                # high-level stop, all groups
                _packet(7, 0, b"\x00"),                    # stop setpoint
                _packet(7, 1, b"\x00" + struct.pack("<I", 0)),  # notify setpoint stop
                _packet(9, 1, b"\x01\x00"),                # supervisor disarm
                _packet(13, 0, b"\x01\x00")]               # legacy platform disarm
    return packets


@dataclass
class Outcome:
    """What the stop did for one drone."""

    uri: str
    reached: bool = False
    rounds: int = 0
    detail: str = ""                 # reached: how we know; not reached: why not
    answered_after: float | None = None  # s from the first round to the first answer
    checked: bool = True             # False: a link whose reachability is not checked


@dataclass
class _Udp:
    out: Outcome
    address: Any = None
    sock: socket.socket | None = None
    refused: bool = False
    error: str | None = None
    first: float | None = None
    answered: float | None = None
    extra: list[bytes] = field(default_factory=list)


def _udp_open(d: _Udp) -> None:
    try:
        parts = urlsplit(d.out.uri)
        host, port = parts.hostname, parts.port
    except ValueError as exc:
        d.error = f"bad UDP URI: {exc}"
        return
    if not host or port is None:
        d.error = "bad UDP URI: expected udp://HOST:PORT"
        return
    try:
        family, kind, proto, _, address = socket.getaddrinfo(host, port,
                                                             type=socket.SOCK_DGRAM)[0]
        d.sock = socket.socket(family, kind, proto)
        d.sock.setblocking(False)
        d.sock.connect(address)   # a connected socket: ICMP port unreachable is reported
    except OSError as exc:
        d.error = f"cannot open a UDP socket to {host}:{port}: {exc.strerror or exc}"
        if d.sock is not None:
            d.sock.close()
            d.sock = None


def _udp_round(d: _Udp, packets: list[bytes], now: float) -> None:
    assert d.sock is not None
    for pk in packets:
        try:
            d.sock.send(pk)
        except ConnectionRefusedError:
            d.refused = True
        except (BlockingIOError, InterruptedError):
            pass
        except OSError as exc:
            d.error = f"cannot send: {exc.strerror or exc}"
    d.out.rounds += 1
    if d.first is None:
        d.first = now


def _udp_read(d: _Udp, now: float) -> None:
    assert d.sock is not None
    for _ in range(256):
        try:
            d.sock.recv(64)
        except ConnectionRefusedError:
            d.refused = True
            continue
        except OSError:
            return
        if d.answered is None:
            d.answered = now


def _stop_udp(uris: list[str], packets: list[bytes], rounds: int, interval: float,
              wait: float) -> list[Outcome]:
    drones = [_Udp(Outcome(uri)) for uri in uris]
    for d in drones:
        _udp_open(d)
    live = [d for d in drones if d.sock is not None]
    round_packets = [*packets, _packet(15, 0, _ECHO)]
    start = time.monotonic()
    deadline = start + (rounds - 1) * interval + wait
    next_round = start
    try:
        while True:
            now = time.monotonic()
            pending = [d for d in live if d.out.rounds < rounds or
                       (d.answered is None and now < deadline)]
            if not pending:
                break
            if now >= next_round:
                for d in pending:
                    _udp_round(d, round_packets, now)
                next_round += interval
                if next_round < now:  # a loaded machine: no burst of late rounds
                    next_round = now + interval
            timeout = max(0.0, min(next_round, deadline) - time.monotonic())
            try:
                readable, _, _ = select.select([d.sock for d in live], [], [], timeout)
            except InterruptedError:
                continue
            now = time.monotonic()
            for d in live:
                if d.sock in readable:
                    _udp_read(d, now)
    finally:
        for d in live:
            assert d.sock is not None
            d.sock.close()
    for d in drones:
        out = d.out
        if d.answered is not None and d.first is not None:
            out.reached, out.answered_after = True, d.answered - d.first
            out.detail = (f"answered {1000 * out.answered_after:.0f} ms after the first "
                          f"round; {out.rounds} rounds")
        elif d.error is not None and d.sock is None:
            out.detail = d.error
        elif d.refused:
            out.detail = (f"nothing listens on that UDP port (ICMP port unreachable); "
                          f"{out.rounds} rounds sent")
        elif d.error is not None:
            out.detail = f"{d.error}; {out.rounds} rounds sent"
        else:
            out.detail = (f"no answer within {(rounds - 1) * interval + wait:.1f} s; "
                          f"{out.rounds} rounds sent")
    return [d.out for d in drones]


# ---------------------------------------------------------------------------- radio
@dataclass
class _RadioTarget:
    out: Outcome
    channel: int
    datarate: int
    address: tuple[int, ...]
    safelink: bool | None = None   # None: not negotiated yet
    up: int = 0
    down: int = 0
    acks: int = 0
    first: float | None = None


def parse_radio_uri(uri: str) -> tuple[str, int, int, tuple[int, ...]]:
    """``radio://DEV/CHANNEL/RATE/ADDRESS`` as cflib reads it: (dongle: index or serial,
    channel, data rate 0/1/2 for 250K/1M/2M, 5 address bytes)."""
    parts = urlsplit(uri)
    path = [p for p in parts.path.strip("/").split("/") if p]
    dongle = parts.netloc or "0"
    channel = int(path[0]) if path else 2
    if not 0 <= channel <= 125:
        raise ValueError(f"channel {channel} is not 0..125")
    datarate = {"250K": 0, "1M": 1, "2M": 2}.get(path[1].upper(), 2) if len(path) > 1 else 2
    text = path[2] if len(path) > 2 else "E7E7E7E7E7"
    address = tuple(bytes.fromhex(text.rjust(10, "0")))
    if len(address) != 5:
        raise ValueError(f"address {text!r} is not 5 bytes of hex")
    return dongle, channel, datarate, address


def _radio_send(radio: Any, t: _RadioTarget, packet: bytes) -> Any:
    data = bytearray(packet)
    if t.safelink:
        data[0] = (data[0] & 0xF3) | t.up << 3 | t.down << 2
    ack = radio.send_packet(data)
    if ack is not None and ack.ack:
        if t.safelink:
            if len(ack.data) and (ack.data[0] & 0x04) == t.down << 2:
                t.down ^= 1
            t.up ^= 1
    return ack


def _radio_round(radio: Any, t: _RadioTarget, packets: list[bytes]) -> None:
    radio.set_channel(t.channel)
    radio.set_data_rate(t.datarate)
    radio.set_address(t.address)
    if t.safelink is None:   # cflib's safelink: enabled with ff 05 01, echoed in the ack
        for _ in range(3):
            ack = radio.send_packet((0xFF, 0x05, 0x01))
            if ack is not None and ack.ack:
                t.acks += 1
                t.safelink = tuple(ack.data) == (0xFF, 0x05, 0x01)
                t.up = t.down = 0
                break
    for pk in packets:
        ack = _radio_send(radio, t, pk)
        if ack is not None and ack.ack:
            t.acks += 1
    t.out.rounds += 1


def _stop_radio(dongle: str, uris: list[str], packets: list[bytes], rounds: int,
                interval: float, wait: float) -> list[Outcome]:
    """One dongle's drones, in turn each round (one Crazyradio serves one at a time)."""
    targets: list[_RadioTarget] = []
    results: list[Outcome] = []
    for uri in uris:
        try:
            _, channel, datarate, address = parse_radio_uri(uri)
        except ValueError as exc:
            results.append(Outcome(uri, detail=f"bad radio URI: {exc}"))
            continue
        target = _RadioTarget(Outcome(uri), channel, datarate, address)
        if "safelink=0" in urlsplit(uri).query:  # as cflib: no safelink on this link
            target.safelink = False
        targets.append(target)
    if not targets:
        return results
    try:
        from cflib.drivers.crazyradio import Crazyradio  # pyusb only, not cflib.crtp

        radio = Crazyradio(devid=int(dongle)) if dongle.isdigit() else \
            Crazyradio(serial=dongle.upper())
    except Exception as exc:  # no dongle, no libusb, no permission, dongle busy
        for t in targets:
            t.out.detail = f"cannot open Crazyradio {dongle}: {exc}"
        return results + [t.out for t in targets]
    try:
        start = time.monotonic()
        deadline = start + (rounds - 1) * interval + wait
        while True:
            now = time.monotonic()
            pending = [t for t in targets if t.out.rounds < rounds or
                       (t.acks == 0 and now < deadline)]
            if not pending:
                break
            for t in pending:
                _radio_round(radio, t, packets)
                if t.acks and t.first is None:
                    t.first = time.monotonic() - start
            time.sleep(max(0.0, start + interval * min(t.out.rounds for t in pending)
                           - time.monotonic()))
    except Exception as exc:  # the dongle went away mid-stop
        for t in targets:
            if not t.acks:
                t.out.detail = f"Crazyradio {dongle} failed: {exc}"
    finally:
        try:
            radio.close()
        except Exception:
            pass
    for t in targets:
        if t.acks:
            t.out.reached, t.out.answered_after = True, t.first
            t.out.detail = (f"radio acked {t.acks} packets"
                            f"{'' if t.safelink else ' (no safelink)'}; {t.out.rounds} rounds")
        elif not t.out.detail:
            t.out.detail = (f"no radio ack in {t.out.rounds} rounds (off, out of range, or "
                            "another channel / address)")
    return results + [t.out for t in targets]


# ---------------------------------------------------------------------------- others
def _stop_cflib(uris: list[str], enable: tuple[str, int] | None,
                cache: str | None) -> list[Outcome]:
    from clae_hw.bridge.stop import stop_uris

    found = stop_uris(uris, enable, cache=cache)
    return [Outcome(uri, reached=problem is None, checked=problem is not None,
                    detail="sent through cflib, not checked" if problem is None else problem)
            for uri, problem in found.items()]


def stop(uris: Sequence[str], enable: tuple[str, int] | None = ENABLE, *,
         rounds: int = ROUNDS, interval: float = INTERVAL, wait: float = ANSWER_WAIT,
         cache: str | None = None) -> list[Outcome]:
    """Stop every drone at once (UDP drones in this thread, each Crazyradio's in a thread
    of its own); one ``Outcome`` per URI, in order."""
    uris = list(uris)
    packets = stop_packets(enable)
    udp = [u for u in uris if u.startswith("udp://")]
    radios: dict[str, list[str]] = {}
    others = []
    for uri in uris:
        if uri.startswith("radio://"):
            radios.setdefault(urlsplit(uri).netloc or "0", []).append(uri)
        elif not uri.startswith("udp://"):
            others.append(uri)
    found: dict[str, Outcome] = {}
    jobs: list[Callable[[], list[Outcome]]] = [
        (lambda d=dongle, us=us: _stop_radio(d, us, packets, rounds, interval, wait))
        for dongle, us in radios.items()]
    if others:
        jobs.append(lambda: _stop_cflib(others, enable, cache))
    threads = []
    for job in jobs:
        def work(job: Callable[[], list[Outcome]] = job) -> None:
            try:
                outcomes = job()
            except Exception as exc:  # never let one link kind take the others down
                outcomes = []
                print(f"warning: {exc!r}", file=sys.stderr)
            for o in outcomes:
                found[o.uri] = o
        thread = threading.Thread(target=work, daemon=True, name="clae-hw-stop")
        thread.start()
        threads.append(thread)
    if udp:
        for o in _stop_udp(udp, packets, rounds, interval, wait):
            found[o.uri] = o
    for thread in threads:
        thread.join(30.0)
    return [found.get(uri) or Outcome(uri, detail="stop did not finish") for uri in uris]


def report(outcomes: list[Outcome]) -> tuple[list[str], str | None]:
    """One line per drone, and the error line naming every drone not reached (or None)."""
    lines = [f"{o.uri}: stop sent, reached ({o.detail})" if o.reached and o.checked
             else f"{o.uri}: stop sent ({o.detail})" if o.reached
             else f"{o.uri}: NOT reached: {o.detail}" for o in outcomes]
    missed = [o.uri for o in outcomes if not o.reached]
    error = (f"{len(missed)} of {len(outcomes)} drone(s) NOT reached: {', '.join(missed)}"
             if missed else None)
    return lines, error


# ---------------------------------------------------------------------------- fast path
def targets(uris: Sequence[str] | None, swarm: Path | str | None) -> list[str]:
    """The URIs to stop: the command line's, or only those of a swarm file."""
    from clae_hw.bridge.errors import BridgeError

    if swarm is not None and uris:
        raise BridgeError("give either URIs or --swarm, not both")
    if swarm is not None:
        from clae_hw.bridge.swarmfile import swarm_uris

        return swarm_uris(swarm)
    if not uris:
        raise BridgeError("no drones: give URIs or --swarm FILE")
    return list(uris)


def resolve_enable(warn: Callable[[str], None]) -> tuple[str, int]:
    """The CLAE enable param from the app source; on any failure, ``ENABLE`` (warned)."""
    try:
        from clae_hw.bridge.names import enable_param

        return enable_param()
    except Exception as exc:  # never refuse a stop over a name
        warn(f"warning: {exc}; switching CLAE off as {ENABLE[0]}")
        return ENABLE


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # one line, exit 2, as the typer command
        raise _UsageError(f"{message} (see 'clae hw stop --help')")


def main(argv: list[str]) -> int:
    """``clae hw stop [URIS...] [--swarm FILE] [--cache DIR]`` (the options of the typer
    command; its ``--help`` goes through typer); exit 0 if every drone was reached, 1 if
    not (naming them), 2 for a usage error."""
    parser = _Parser(prog="clae hw stop", add_help=False)
    parser.add_argument("uris", nargs="*")
    parser.add_argument("--swarm")
    parser.add_argument("--cache")
    try:
        args = parser.parse_args(argv)
        uris = targets(args.uris, args.swarm)
    except Exception as exc:  # usage, BridgeError (a bad swarm file, no drones)
        print(f"error: {exc}", file=sys.stderr)
        return 2
    enable = resolve_enable(lambda line: print(line, file=sys.stderr))
    lines, error = report(stop(uris, enable, cache=args.cache))
    for line in lines:
        print(line)
    sys.stdout.flush()
    if error is not None:
        print(f"error: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":  # python -m clae_hw.estop URIS...
    sys.exit(main(sys.argv[1:]))
