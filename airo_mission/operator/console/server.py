"""The console's server: uvicorn in a background thread with its own event loop, bound before the run.

The socket is bound when the server is made (before the session and its run
directory exist), so a port in use is a one-line error and no half-started
run; port 0 picks a free one. The tick loop never waits for the server: the
app reads what the tick thread published and puts commands on the session's
thread-safe queue.
"""

from __future__ import annotations

import asyncio
import secrets
import sys
import threading
from typing import Any, TextIO

from airo_mission.errors import ConfigError
from airo_mission.operator.listen import bind_listener, is_any

__all__ = ["ConsoleServer", "parse_bind", "DEFAULT_HOST", "DEFAULT_PORT"]

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8080
_READY_TIMEOUT_S = 30.0


def parse_bind(text: str) -> tuple[str, int]:
    """``[HOST:]PORT`` -> (host, port); ConfigError naming what was wrong."""
    host, sep, port_text = text.rpartition(":")
    host = host if sep else DEFAULT_HOST
    host = host.strip("[]") or DEFAULT_HOST
    try:
        port = int(port_text)
    except ValueError:
        raise ConfigError(f"--console {text!r}: expected [HOST:]PORT, e.g. 8080 or 0.0.0.0:8080") from None
    if not 0 <= port <= 65535:
        raise ConfigError(f"--console {text!r}: port {port} is not in 0..65535")
    return host, port


class ConsoleServer:
    """One console: a bound socket, a token, and (after ``start(app)``) uvicorn serving in a thread."""

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT) -> None:
        self.host = host
        self.sock = bind_listener(host, port, "--console")
        self.port = int(self.sock.getsockname()[1])
        self.token = secrets.token_urlsafe(24)
        self._server: Any = None
        self._thread: threading.Thread | None = None

    @property
    def allowed_hosts(self) -> list[str]:
        """Host headers the app accepts: the bound address and the loopback names (any, bound to all)."""
        if is_any(self.host):
            return ["*"]
        return sorted({self.host, "127.0.0.1", "localhost"})

    @property
    def url(self) -> str:
        host = "127.0.0.1" if is_any(self.host) else self.host
        host = f"[{host}]" if ":" in host else host
        return f"http://{host}:{self.port}/?token={self.token}"

    def start(self, app: Any, out: TextIO | None = None, *, announce: bool = True) -> None:
        """Serve ``app`` in a background thread; the URL with the token goes to ``out`` (stderr)."""
        import uvicorn

        config = uvicorn.Config(app, log_level="warning", lifespan="off", timeout_graceful_shutdown=1,
                                access_log=False)
        self._server = server = uvicorn.Server(config)

        def serve() -> None:
            asyncio.run(server.serve(sockets=[self.sock]))

        self._thread = threading.Thread(target=serve, name="airo-console", daemon=True)
        self._thread.start()
        ready = threading.Event()
        for _ in range(int(_READY_TIMEOUT_S / 0.01)):
            if server.started or not self._thread.is_alive():
                ready.set()
                break
            ready.wait(0.01)
        if not server.started:
            raise ConfigError(f"the console did not start on {self.host}:{self.port}")
        if announce:
            print(f"airo-mission console: {self.url}", file=out or sys.stderr, flush=True)

    def stop(self) -> None:
        """Stop serving (idempotent): open streams get a second to end."""
        if self._server is not None:
            self._server.should_exit = True
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None
        self.sock.close()
