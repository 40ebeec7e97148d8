"""The CRTP server of one software Crazyflie on a UDP port, for unmodified cflib.

One datagram is one CRTP packet ``[header][payload <= 30]``. The peer is whoever sent the
last non-null packet (cflib's connected socket); null packets (cflib's scan probe
``b'\\xff'``) are answered to their sender only. Served (see ``hw_bridge/README.md``):
link echo / source, null, platform version / firmware tag / device type, appchannel,
log TOC V2 and blocks, param TOC V2, read, write and misc, memory count (0), commander
setpoints (ports 3, 7), high-level commander (port 8) and supervisor (port 9).
"""

from __future__ import annotations

import errno
import logging
import socket
import struct
import time
from collections import Counter
from types import TracebackType

from clae_hw.appsource import FirmwareTocs, load_tocs
from clae_hw.commands import Arm, CrashRecovery, GoTo, Land, SetGroupMask, Stop, Takeoff, decode
from clae_hw.crtp import (
    MAX_PAYLOAD,
    NULL_REPLY,
    PROTOCOL_VERSION,
    SOURCE_NAME,
    LinkChannel,
    LogChannel,
    LogCmd,
    MemCmd,
    ParamChannel,
    ParamMisc,
    PlatformChannel,
    Port,
    TocCmd,
    header,
    is_null,
)
from clae_hw.model import DroneModel
from clae_hw.sitl.faults import Faults
from clae_hw.sitl.logblocks import MAX_BLOCKS, MAX_OPS, LogBlock, LogBlocks
from clae_hw.sitl.reactor import Reactor
from clae_hw.toc import Toc, TocEntry, pack_value, unpack_value

logger = logging.getLogger(__name__)

SUPERVISOR_GET_STATE = 0x0C
SUPERVISOR_REPLY = 0x80


class SoftCrazyflie:
    """A software Crazyflie: CRTP over UDP on ``host:port``, backed by a ``DroneModel``.

    ``reactor``: share one event-loop thread between drones (``SoftSwarm`` does); without
    it the server runs its own. ``faults``: loss, latency and silence, changeable while it
    runs. ``tocs``: the param / log TOCs (read from the firmware app source by default).
    """

    def __init__(self, model: DroneModel, port: int, host: str = "127.0.0.1", *,
                 tocs: FirmwareTocs | None = None, faults: Faults | None = None,
                 reactor: Reactor | None = None, firmware_tag: str = "clae-sitl",
                 device_type: str = "Crazyflie 2.1 (clae SITL)") -> None:
        self.model = model
        self.tocs = tocs if tocs is not None else load_tocs()
        self.faults = faults if faults is not None else Faults()
        self.firmware_tag = firmware_tag
        self.device_type = device_type
        self.stats: Counter[str] = Counter()
        self.logs = LogBlocks(self.tocs.logs)
        self.armed = False
        self.group_mask = 0
        self._peer: tuple[str, int] | None = None
        self._closed = False
        self._warned: set[str] = set()
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, port))
        except OSError as exc:
            self._sock.close()
            raise OSError(exc.errno, f"cannot serve a software Crazyflie on udp://{host}:{port}: "
                                     f"{exc.strerror}") from exc
        self.host, self.port = self._sock.getsockname()[:2]
        self._own_reactor = reactor is None
        self.reactor = reactor if reactor is not None else Reactor(f"clae-hw-cf-{self.port}")
        self._handlers = {
            Port.LINK: self._on_link,
            Port.PLATFORM: self._on_platform,
            Port.LOG: self._on_log,
            Port.PARAM: self._on_param,
            Port.MEM: self._on_mem,
            Port.SETPOINT: self._on_command,
            Port.SETPOINT_GENERIC: self._on_command,
            Port.SETPOINT_HL: self._on_command,
            Port.SUPERVISOR: self._on_supervisor,
        }
        self.reactor.register(self._sock, self._on_readable)

    # ---------------------------------------------------------------- public

    @property
    def uri(self) -> str:
        """The cflib URI, ``udp://host:port``."""
        return f"udp://{self.host}:{self.port}"

    def silence(self) -> None:
        """Stop answering and sending (emulates a lost link); ``resume()`` undoes it."""
        self.faults.silence()

    def resume(self) -> None:
        """Answer and send again after ``silence()``."""
        self.faults.resume()

    def send_appchannel(self, data: bytes) -> None:
        """Send an appchannel packet (port 13 channel 2) to the peer; thread-safe."""
        data = bytes(data)
        if len(data) > MAX_PAYLOAD:
            raise ValueError(f"appchannel packets carry at most {MAX_PAYLOAD} bytes")
        self.reactor.call_soon(lambda: self._send(Port.PLATFORM, PlatformChannel.APPCHANNEL,
                                                  data))

    def send_console(self, text: str) -> None:
        """Print ``text`` on cflib's console (port 0), in 30-byte packets; thread-safe."""
        raw = text.encode()
        for i in range(0, len(raw), MAX_PAYLOAD):
            chunk = raw[i:i + MAX_PAYLOAD]
            self.reactor.call_soon(lambda c=chunk: self._send(Port.CONSOLE, 0, c))

    def close(self) -> None:
        """Stop serving: log blocks stop, the socket closes (and an own reactor stops)."""
        if self._closed:
            return
        self._closed = True
        self.reactor.unregister(self._sock)
        for block in self.logs.reset():
            if block.timer is not None:
                block.timer.cancel()
        self._sock.close()
        if self._own_reactor:
            self.reactor.close()

    def __enter__(self) -> SoftCrazyflie:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    # ---------------------------------------------------------------- I/O

    def _on_readable(self) -> None:
        for _ in range(64):
            try:
                raw, addr = self._sock.recvfrom(64)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                self.stats["recv_errors"] += 1
                return
            if not raw or self.faults.drop_in():
                continue
            self.stats["rx"] += 1
            head, payload = raw[0], raw[1:]
            if is_null(head):
                self.stats["null"] += 1
                self._transmit(NULL_REPLY, addr)
                continue
            self._peer = addr
            handler = self._handlers.get(head >> 4)
            if handler is None:
                self.stats[f"unhandled_port_{head >> 4}"] += 1
                continue
            try:
                handler(head & 0x03, payload, head)
            except Exception:  # a model error must not take the link down
                self.stats["handler_errors"] += 1
                logger.exception("%s: handling port %d failed", self.uri, head >> 4)

    def _send(self, port: int, channel: int, payload: bytes) -> None:
        if self._peer is not None:
            self._transmit(bytes((header(port, channel),)) + payload, self._peer)

    def _transmit(self, datagram: bytes, addr: tuple[str, int]) -> None:
        if self._closed or self.faults.drop_out():
            return
        delay = self.faults.latency_ms
        if delay > 0:
            self.reactor.call_later(delay / 1000.0, lambda: self._sendto(datagram, addr))
        else:
            self._sendto(datagram, addr)

    def _sendto(self, datagram: bytes, addr: tuple[str, int]) -> None:
        if self._closed:
            return
        try:
            self._sock.sendto(datagram, addr)
            self.stats["tx"] += 1
        except OSError:
            self.stats["send_errors"] += 1

    def _warn_once(self, key: str, message: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            logger.warning("%s: %s", self.uri, message)

    # ---------------------------------------------------------------- link, platform, mem

    def _on_link(self, channel: int, data: bytes, head: int) -> None:
        if channel == LinkChannel.ECHO:
            self.stats["echo"] += 1
            if self._peer is not None:
                self._transmit(bytes((head,)) + data, self._peer)
        elif channel == LinkChannel.SOURCE:
            self._send(Port.LINK, LinkChannel.SOURCE, SOURCE_NAME.ljust(MAX_PAYLOAD, b"\0"))

    def _on_platform(self, channel: int, data: bytes, head: int) -> None:
        if channel == PlatformChannel.APPCHANNEL:
            self.stats["appchannel_rx"] += 1
            self.model.on_appchannel(bytes(data))
        elif channel == PlatformChannel.VERSION and data:
            if data[0] == PlatformChannel.GET_PROTOCOL:
                reply = struct.pack("<Bi", PlatformChannel.GET_PROTOCOL, PROTOCOL_VERSION)
            elif data[0] == PlatformChannel.GET_FIRMWARE:
                reply = bytes((data[0],)) + self.firmware_tag.encode()[:MAX_PAYLOAD - 1]
            elif data[0] == PlatformChannel.GET_DEVICE_TYPE:
                reply = bytes((data[0],)) + self.device_type.encode()[:MAX_PAYLOAD - 1]
            else:
                return
            self._send(Port.PLATFORM, PlatformChannel.VERSION, reply)
        elif channel == PlatformChannel.COMMAND:
            self._on_command(channel, data, head)

    def _on_mem(self, channel: int, data: bytes, head: int) -> None:
        if channel == 0 and data and data[0] == MemCmd.INFO_NBR:
            self._send(Port.MEM, 0, bytes((MemCmd.INFO_NBR, 0)))
        else:
            self.stats["mem_other"] += 1

    # ---------------------------------------------------------------- TOCs

    def _on_toc(self, port: int, toc: Toc, data: bytes) -> None:
        if not data:
            return
        if data[0] == TocCmd.GET_INFO_V2:
            reply = struct.pack("<BHI", TocCmd.GET_INFO_V2, len(toc), toc.crc)
            if port == Port.LOG:
                reply += bytes((MAX_BLOCKS, MAX_OPS))
            self.stats[f"{toc.kind}_toc_info"] += 1
            self._send(port, 0, reply)
        elif data[0] == TocCmd.GET_ITEM_V2 and len(data) >= 3:
            ident = data[1] | data[2] << 8
            self.stats[f"{toc.kind}_toc_item"] += 1
            if toc.get(ident) is not None:
                self._send(port, 0, bytes(data[:3]) + toc.item_bytes(ident))

    # ---------------------------------------------------------------- log

    def _on_log(self, channel: int, data: bytes, head: int) -> None:
        if channel == LogChannel.TOC:
            self._on_toc(Port.LOG, self.tocs.logs, data)
            return
        if channel != LogChannel.SETTINGS or not data:
            return
        cmd = data[0]
        block_id = data[1] if len(data) > 1 else 0
        self.stats[f"log_cmd_{cmd}"] += 1
        if cmd == LogCmd.CREATE_V2:
            err = self.logs.create(block_id, data[2:])
        elif cmd == LogCmd.APPEND_V2:
            err = self.logs.append(block_id, data[2:])
        elif cmd == LogCmd.DELETE:
            self._cancel(self.logs.blocks.get(block_id))
            err = self.logs.delete(block_id)
        elif cmd in (LogCmd.START, LogCmd.START_V2):
            if cmd == LogCmd.START:
                period = data[2] * 10 if len(data) > 2 else 0
            else:
                period = data[2] | data[3] << 8 if len(data) > 3 else 0
            err = self.logs.start(block_id, period)
            if err == 0:
                self._schedule(self.logs.blocks[block_id])
        elif cmd == LogCmd.STOP:
            self._cancel(self.logs.blocks.get(block_id))
            err = self.logs.stop(block_id)
        elif cmd == LogCmd.RESET:
            for block in self.logs.reset():
                self._cancel(block)
            block_id, err = 0, 0
        else:
            err = errno.ENOEXEC
        self._send(Port.LOG, LogChannel.SETTINGS, bytes((cmd, block_id, err)))

    @staticmethod
    def _cancel(block: LogBlock | None) -> None:
        if block is not None and block.timer is not None:
            block.timer.cancel()
            block.timer = None

    def _schedule(self, block: LogBlock) -> None:
        self._cancel(block)
        if block.period_ms <= 0:  # the firmware's single shot
            self._send_block(block)
            return
        block.due = time.monotonic() + block.period_ms / 1000.0
        block.timer = self.reactor.call_at(block.due, lambda: self._fire(block))

    def _fire(self, block: LogBlock) -> None:
        if not block.running or self._closed or self.logs.blocks.get(block.id) is not block:
            return
        now, period = time.monotonic(), block.period_ms / 1000.0
        # on time: keep the phase; more than half a period late (a loaded machine): the
        # next sample a period from now, as a timer would, so that samples stay at least
        # half a period apart (not a burst with equal millisecond timestamps)
        late = now - block.due
        block.due = block.due + period if late <= period / 2 else now + period
        block.timer = self.reactor.call_at(block.due, lambda: self._fire(block))
        self._send_block(block)

    def _send_block(self, block: LogBlock) -> None:
        if self.faults.silent or self._peer is None:
            self.faults.dropped_out += 1
            return
        try:
            stamp = int(self.model.clock_ms()) & 0xFFFFFF
            values = [self.model.log_value(entry.full_name) for entry, _ in block.variables]
        except Exception as exc:
            self._warn_once("log_value", f"model failed to give log values: {exc!r}")
            return
        self.stats["log_data"] += 1
        self._send(Port.LOG, LogChannel.DATA,
                   bytes((block.id,)) + stamp.to_bytes(3, "little") + block.pack(values))

    # ---------------------------------------------------------------- params

    def _param_bytes(self, entry: TocEntry, ident: int) -> bytes:
        try:
            value = self.model.get_param(entry.full_name)
        except Exception as exc:
            self._warn_once(f"param {entry.full_name}", f"model has no {entry.full_name}: "
                                                        f"{exc!r}; serving 0")
            value = 0
        return pack_value(self.tocs.params.code(ident), value)

    def _set_param(self, entry: TocEntry, ident: int, raw: bytes) -> bytes | None:
        """Set from raw bytes; the packed value as stored, or None if too short."""
        code = self.tocs.params.code(ident)
        try:
            value = unpack_value(code, raw)
        except ValueError:
            return None
        self.model.set_param(entry.full_name, value)
        self.stats["param_set"] += 1
        return pack_value(code, value)

    def _on_param(self, channel: int, data: bytes, head: int) -> None:
        toc = self.tocs.params
        if channel == ParamChannel.TOC:
            self._on_toc(Port.PARAM, toc, data)
            return
        if channel == ParamChannel.MISC:
            self._on_param_misc(data)
            return
        if len(data) < 2:
            return
        ident = data[0] | data[1] << 8
        entry = toc.get(ident)
        if channel == ParamChannel.READ:
            self.stats["param_read"] += 1
            if entry is None:
                self._send(Port.PARAM, channel, bytes(data[:2]) + bytes((errno.ENOENT,)))
            else:
                self._send(Port.PARAM, channel, bytes(data[:2]) + b"\0" +
                           self._param_bytes(entry, ident))
        elif channel == ParamChannel.WRITE:
            self.stats["param_write"] += 1
            if entry is None:
                self._send(Port.PARAM, channel, bytes(data[:2]) + bytes((errno.ENOENT,)))
            elif not entry.readonly:  # the firmware does not answer writes to read-only params
                stored = self._set_param(entry, ident, data[2:])
                if stored is not None:
                    self._send(Port.PARAM, channel, bytes(data[:2]) + stored)

    def _on_param_misc(self, data: bytes) -> None:
        toc = self.tocs.params
        if not data:
            return
        cmd = data[0]
        self.stats[f"param_misc_{cmd}"] += 1
        if cmd == ParamMisc.SET_BY_NAME:
            parts = data[1:].split(b"\0", 2)
            if len(parts) < 3 or not parts[2]:
                return
            name_bytes = data[1:1 + len(parts[0]) + len(parts[1]) + 2]
            full = f"{parts[0].decode(errors='replace')}.{parts[1].decode(errors='replace')}"
            err = errno.ENOENT
            if full in toc:
                ident = toc.id_of(full)
                entry = toc.entries[ident]
                if entry.readonly:
                    err = errno.EACCES
                elif (parts[2][0] & 0x0F) != (entry.type & 0x0F):
                    err = errno.EINVAL
                else:
                    stored = self._set_param(entry, ident, parts[2][1:])
                    err = 0 if stored is not None else errno.EINVAL
                    if stored is not None:
                        self._send(Port.PARAM, ParamChannel.MISC,
                                   struct.pack("<BH", ParamMisc.VALUE_UPDATED, ident) + stored)
            self._send(Port.PARAM, ParamChannel.MISC, bytes((cmd,)) + name_bytes + bytes((err,)))
            return
        if len(data) < 3:
            return
        ident = data[1] | data[2] << 8
        entry = toc.get(ident)
        prefix = bytes(data[:3])
        if entry is None:
            self._send(Port.PARAM, ParamChannel.MISC, prefix + bytes((errno.ENOENT,)))
        elif cmd == ParamMisc.GET_EXTENDED_TYPE_V2:
            self._send(Port.PARAM, ParamChannel.MISC, prefix + bytes((0, int(entry.persistent))))
        elif cmd == ParamMisc.GET_DEFAULT_VALUE_V2:
            self._send(Port.PARAM, ParamChannel.MISC, prefix + b"\0" +
                       pack_value(toc.code(ident), entry.default))
        elif cmd in (ParamMisc.PERSISTENT_STORE, ParamMisc.PERSISTENT_GET_STATE,
                     ParamMisc.PERSISTENT_CLEAR):
            self._send(Port.PARAM, ParamChannel.MISC, prefix + bytes((errno.ENOENT,)))

    # ---------------------------------------------------------------- commands

    def _on_supervisor(self, channel: int, data: bytes, head: int) -> None:
        if channel == 0 and data and data[0] == SUPERVISOR_GET_STATE:
            info = getattr(self.model, "supervisor_info", None)
            bits = info() if info is not None else \
                0b1 | (int(self.armed) << 1) | (int(self.armed) << 3)
            self._send(Port.SUPERVISOR, channel,
                       struct.pack("<BH", SUPERVISOR_REPLY | SUPERVISOR_GET_STATE, bits))
            return
        self._on_command(channel, data, head)

    def _on_command(self, channel: int, data: bytes, head: int) -> None:
        port = head >> 4
        command = decode(port, channel, data)
        if command is None:
            self.stats[f"undecoded_port_{port}"] += 1
            return
        if isinstance(command, SetGroupMask):
            self.group_mask = command.group_mask
        elif isinstance(command, Takeoff | Land | Stop | GoTo):
            mask = command.group_mask
            if mask and not mask & self.group_mask:
                self.stats["hl_other_group"] += 1
                return
        if isinstance(command, Arm):
            self.armed = command.arm
        self.stats[type(command).__name__] += 1
        self.model.on_command(command)  # before the reply: what is confirmed has happened
        supervisor = getattr(self.model, "supervisor", None)
        if isinstance(command, Arm) and supervisor is not None:
            self.armed = supervisor.armed  # the supervisor decides (auto-arming, states)
        if isinstance(command, Arm) and port == Port.SUPERVISOR:
            self._send(Port.SUPERVISOR, channel,
                       bytes((SUPERVISOR_REPLY | data[0], 1, int(self.armed))))
        elif isinstance(command, CrashRecovery):
            self._send(Port.SUPERVISOR, channel, bytes((SUPERVISOR_REPLY | data[0], 1, 1)))
