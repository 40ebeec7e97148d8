"""Just enough of the Chrome DevTools protocol to evaluate JavaScript in a page (stdlib only).

A minimal RFC 6455 websocket client: masked text frames out, unmasked frames in.
"""

from __future__ import annotations

import base64
import json
import os
import socket
import struct
import time
import urllib.request
from pathlib import Path
from urllib.parse import urlsplit


class DevToolsPage:
    """A websocket to one page target of a Chromium started with --remote-debugging-port=0."""

    def __init__(self, profile: Path, url_prefix: str, timeout: float = 20.0):
        deadline = time.monotonic() + timeout
        ws_url = None
        while ws_url is None:
            if time.monotonic() > deadline:
                raise TimeoutError("no DevTools page target")
            time.sleep(0.1)
            port_file = profile / "DevToolsActivePort"
            if not port_file.exists() or not port_file.read_text().strip():
                continue
            port = int(port_file.read_text().split()[0])
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=2) as r:
                    targets = json.load(r)
            except OSError:
                continue
            ws_url = next((t["webSocketDebuggerUrl"] for t in targets
                           if t.get("type") == "page" and t.get("url", "").startswith(url_prefix)),
                          None)
        parts = urlsplit(ws_url)
        self._sock = socket.create_connection((parts.hostname, parts.port), timeout=10)
        key = base64.b64encode(os.urandom(16)).decode()
        self._sock.sendall(
            f"GET {parts.path} HTTP/1.1\r\nHost: {parts.hostname}:{parts.port}\r\n"
            f"Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
            "Sec-WebSocket-Version: 13\r\n\r\n".encode())
        head = b""
        while b"\r\n\r\n" not in head:
            head += self._sock.recv(1)
        if b" 101 " not in head.split(b"\r\n")[0]:
            raise ConnectionError(head.decode(errors="replace"))
        self._next_id = 0

    def evaluate(self, expression: str):
        """The value of a JavaScript expression in the page (``None`` if it threw)."""
        self._next_id += 1
        self._send(json.dumps({"id": self._next_id, "method": "Runtime.evaluate",
                               "params": {"expression": expression, "returnByValue": True}}))
        while True:
            reply = json.loads(self._recv())
            if reply.get("id") == self._next_id:
                result = reply["result"]
                return None if "exceptionDetails" in result else result["result"].get("value")

    def close(self) -> None:
        self._sock.close()

    def _send(self, text: str) -> None:
        data, mask = text.encode(), os.urandom(4)
        n = len(data)
        size = bytes([0x80 | n]) if n < 126 else (
            bytes([0x80 | 126]) + struct.pack(">H", n) if n < 65536
            else bytes([0x80 | 127]) + struct.pack(">Q", n))
        self._sock.sendall(b"\x81" + size + mask + bytes(b ^ mask[i % 4]
                                                         for i, b in enumerate(data)))

    def _recv(self) -> str:
        message = b""
        while True:
            first, second = self._read(2)
            n = second & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._read(8))[0]
            message += self._read(n)
            if first & 0x80:  # FIN
                return message.decode()

    def _read(self, n: int) -> bytes:
        out = b""
        while len(out) < n:
            chunk = self._sock.recv(n - len(out))
            if not chunk:
                raise ConnectionError("DevTools websocket closed")
            out += chunk
        return out
