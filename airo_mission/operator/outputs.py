"""``--console [HOST:]PORT`` and ``--foxglove [[HOST:]PORT]`` on run and dry-run: the live outputs of a run.

:meth:`LiveOutputs.prepare` runs before the session exists: it checks that
the extras are installed (one line, exit 2, otherwise) and binds the ports,
so a taken port never leaves a half-started run directory behind.
:meth:`attach` subscribes the console's source and the Foxglove bridge to
the session; :meth:`running` serves while the run goes and stops both after.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

from airo_mission.errors import ConfigError

__all__ = ["add_live_arguments", "LiveOutputs", "require_extra", "parse_foxglove_bind"]

_EXTRAS = {"console": ("starlette", "uvicorn"), "foxglove": ("foxglove",)}


def add_live_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--console", metavar="[HOST:]PORT",
        help="serve the web operator console there (127.0.0.1 unless a HOST is given; the URL with the "
             "run's command token is printed on stderr; docs/operating.md)",
    )
    p.add_argument(
        "--foxglove", nargs="?", const="8765", metavar="[HOST:]PORT",
        help="publish the run on a Foxglove WebSocket server (127.0.0.1 unless a HOST is given, default "
             "port 8765); a handshake from a web page other than app.foxglove.dev is refused (docs/security.md)",
    )
    p.add_argument(
        "--foxglove-origin", action="append", default=[], metavar="ORIGIN",
        help="also accept Foxglove WebSocket handshakes from this web origin (e.g. https://foxglove.example.org)",
    )


def parse_foxglove_bind(text: str) -> tuple[str, int]:
    """``[HOST:]PORT`` of --foxglove -> (host, port); ConfigError naming what was wrong."""
    host, sep, port_text = str(text).rpartition(":")
    host = (host if sep else "127.0.0.1").strip("[]") or "127.0.0.1"
    try:
        port = int(port_text)
    except ValueError:
        raise ConfigError(f"--foxglove {text!r}: expected [HOST:]PORT, e.g. 8765 or 0.0.0.0:8765") from None
    if not 0 <= port <= 65535:
        raise ConfigError(f"--foxglove {text}: port is not in 0..65535")
    return host, port


def _check_origin(origin: str) -> str:
    from urllib.parse import urlsplit

    parts = urlsplit(origin)
    if parts.scheme not in ("http", "https") or not parts.netloc or parts.path not in ("", "/"):
        raise ConfigError(f"--foxglove-origin {origin!r}: expected an origin such as https://foxglove.example.org")
    return origin


def require_extra(option: str, extra: str) -> None:
    """ConfigError (exit 2) naming the extra when its packages are not installed."""
    missing = []
    for module in _EXTRAS[extra]:
        try:
            importlib.import_module(module)
        except ImportError:
            missing.append(module)
    if missing:
        raise ConfigError(f"{option} needs the '{extra}' extra: pip install 'airo-mission[{extra}]' "
                          f"(missing: {', '.join(missing)})")


class LiveOutputs:
    """The console server and the Foxglove bridge of one run (either may be absent)."""

    def __init__(self, console: Any = None, foxglove: Any = None) -> None:
        self.console = console
        self.foxglove = foxglove
        self.source: Any = None

    @classmethod
    def prepare(cls, args: argparse.Namespace, mission_name: str) -> LiveOutputs:
        bind = getattr(args, "console", None)
        fox_bind = getattr(args, "foxglove", None)
        origins = [_check_origin(o) for o in getattr(args, "foxglove_origin", None) or []]
        if bind is not None:
            require_extra("--console", "console")
        if fox_bind is not None:
            require_extra("--foxglove", "foxglove")
            fox_host, fox_port = parse_foxglove_bind(fox_bind)
        console = foxglove = None
        if bind is not None:
            from airo_mission.operator.console.server import ConsoleServer, parse_bind

            console = ConsoleServer(*parse_bind(bind))
        try:
            if fox_bind is not None:
                from airo_mission.operator.foxglove_bridge import FoxgloveBridge

                foxglove = FoxgloveBridge(fox_port, name=mission_name, host=fox_host, allowed_origins=origins)
        except BaseException:
            if console is not None:
                console.stop()
            raise
        return cls(console, foxglove)

    def attach(self, session: Any) -> None:
        if self.console is not None:
            from airo_mission.operator.console.live import LiveSource

            self.source = LiveSource(session)
            session.subscribe(self.source)
        if self.foxglove is not None:
            session.subscribe(self.foxglove)
            self.foxglove.attach_backend(session.backend)

    @contextmanager
    def running(self) -> Iterator[None]:
        try:
            if self.console is not None and self.source is not None:
                from airo_mission.operator.console.app import create_app

                app = create_app(self.source, token=self.console.token, allowed_hosts=self.console.allowed_hosts)
                self.console.start(app, sys.stderr)
            if self.foxglove is not None:
                self.foxglove.announce(sys.stderr)
            yield
        finally:
            self.close()

    def close(self) -> None:
        """Stop what was started (idempotent)."""
        try:
            if self.source is not None:
                self.source.close()
            if self.console is not None:
                self.console.stop()
        finally:
            if self.foxglove is not None:
                self.foxglove.close()
