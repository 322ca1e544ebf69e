"""``--console [HOST:]PORT`` and ``--foxglove [PORT]`` on run and dry-run: the live outputs of a run.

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

__all__ = ["add_live_arguments", "LiveOutputs", "require_extra"]

_EXTRAS = {"console": ("starlette", "uvicorn"), "foxglove": ("foxglove",)}


def add_live_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--console", metavar="[HOST:]PORT",
        help="serve the web operator console there (127.0.0.1 unless a HOST is given; the URL with the "
             "run's command token is printed on stderr; docs/operating.md)",
    )
    p.add_argument(
        "--foxglove", nargs="?", const=8765, type=int, metavar="PORT",
        help="publish the run on a Foxglove WebSocket server on 127.0.0.1 (default port 8765)",
    )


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
        fox_port = getattr(args, "foxglove", None)
        if bind is not None:
            require_extra("--console", "console")
        if fox_port is not None:
            require_extra("--foxglove", "foxglove")
            if not 0 <= fox_port <= 65535:
                raise ConfigError(f"--foxglove {fox_port}: port is not in 0..65535")
        console = foxglove = None
        if bind is not None:
            from airo_mission.operator.console.server import ConsoleServer, parse_bind

            console = ConsoleServer(*parse_bind(bind))
        try:
            if fox_port is not None:
                from airo_mission.operator.foxglove_bridge import FoxgloveBridge

                foxglove = FoxgloveBridge(fox_port, name=mission_name)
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
