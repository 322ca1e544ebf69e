"""The listening socket of an operator-facing server (the web console, the Foxglove guard).

Both bind before anything else starts, so a taken port is a one-line
ConfigError naming the option, never a traceback from inside a server thread;
both accept Host headers by the same rule (:func:`is_any`).
"""

from __future__ import annotations

import ipaddress
import socket

from airo_mission.errors import ConfigError

__all__ = ["bind_listener", "is_any"]


def is_any(host: str) -> bool:
    """True for a wildcard address (0.0.0.0, ::): any Host header may name the machine then."""
    try:
        return ipaddress.ip_address(host).is_unspecified
    except ValueError:
        return False


def bind_listener(host: str, port: int, option: str) -> socket.socket:
    """A TCP socket bound to ``host:port`` and listening; ConfigError (exit 2) naming ``option`` if not."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        raise ConfigError(f"{option} {host}:{port}: cannot listen there ({exc.strerror or exc})") from None
    sock.listen(64)
    return sock
