"""The live browser view: ``page.html`` and the swarm picture as polled JSON.

Routes: ``/`` is the page; ``/api/state`` is :meth:`SwarmSnapshot.view` of one env as JSON
(the page polls it about 30 times a second and reports its measured drawing rate back
as ``?fps=..&frames=..``, kept in :attr:`TelemetryServer.client`).
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Callable
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Any
from urllib.parse import parse_qs, urlsplit

from clae_sdk.errors import ClaeError
from clae_sdk.telemetry.snapshot import SwarmSnapshot


class TelemetryServer:
    """Serve the live view of ``snapshot`` on ``http://host:port/`` from a daemon thread.

    ``port=0`` picks a free port (see :attr:`url`). ``env``: the env the page shows.
    ``extra``: a function whose dict is merged into every ``/api/state`` answer.
    """

    def __init__(self, snapshot: SwarmSnapshot, *, host: str = "127.0.0.1", port: int = 0,
                 env: int = 0, extra: Callable[[], dict[str, Any]] | None = None):
        self.snapshot, self.env, self.extra = snapshot, env, extra
        self.client: dict[str, float] = {}
        self.page = resources.files("clae_sdk.telemetry").joinpath("page.html").read_bytes()
        try:
            self._httpd = ThreadingHTTPServer((host, port), _handler_for(self))
        except OSError as exc:
            raise ClaeError(f"--port {port}: cannot serve on {host}:{port} ({exc.strerror})") \
                from None
        self._httpd.daemon_threads = True
        self._thread = threading.Thread(target=self._httpd.serve_forever,
                                        name="clae-telemetry-http", daemon=True)

    @property
    def url(self) -> str:
        host, port = self._httpd.server_address[:2]
        return f"http://{host}:{port}/"

    def start(self) -> TelemetryServer:
        """Start serving; returns ``self``."""
        self._thread.start()
        return self

    def close(self) -> None:
        """Stop serving."""
        if self._thread.is_alive():
            self._httpd.shutdown()
        self._httpd.server_close()

    def __enter__(self) -> TelemetryServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def state_json(self, query: dict[str, list[str]]) -> bytes:
        """The ``/api/state`` body; records the page's fps report if the query has one."""
        if "fps" in query:
            try:
                self.client = {"fps": float(query["fps"][0]),
                               "frames": float(query.get("frames", ["0"])[0]),
                               "time": time.time()}
            except ValueError:
                pass
        view = self.snapshot.view(self.env)
        view["env"] = self.env
        if self.extra is not None:
            view.update(self.extra())
        try:
            return json.dumps(view, allow_nan=False).encode()
        except ValueError:  # browsers' JSON has no NaN or Infinity
            return json.dumps(_finite(view)).encode()


def _finite(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_finite(v) for v in value]
    return value


def _handler_for(server: TelemetryServer) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802 (http.server's naming)
            url = urlsplit(self.path)
            if url.path in ("/", "/index.html"):
                self._send(server.page, "text/html; charset=utf-8")
            elif url.path == "/api/state":
                self._send(server.state_json(parse_qs(url.query)), "application/json")
            else:
                self.send_error(HTTPStatus.NOT_FOUND)

        def _send(self, body: bytes, content_type: str) -> None:
            self.send_response(HTTPStatus.OK)
            self.send_header("Content-Type", content_type)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args: Any) -> None:  # keep the terminal for the user
            pass

    return Handler
