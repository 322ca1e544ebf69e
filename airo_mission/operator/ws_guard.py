"""The Foxglove server's front door: a WebSocket handshake is checked for Origin and Host before it is let through.

foxglove-sdk's server (Rust, no hook) accepts a handshake from any Origin,
so any web page the operator has open could open ``ws://127.0.0.1:8765``
and read the live run (issue 29 item 4). This guard listens on the address
the operator asked for, reads the HTTP upgrade request (at most 16 kB, 10 s),
and checks it as the console checks its commands:

- ``Host`` must name the bound address or a loopback name (DNS rebinding:
  a hostile name resolving to 127.0.0.1 carries its own name here): 400;
- ``Origin``, when present (browsers always send it; native clients such as
  the Foxglove desktop app's main process and python clients do not), must
  be one of the allowed origins (``https://app.foxglove.dev`` and any given
  with ``--foxglove-origin``): 403. ``null`` (a sandboxed frame) is refused.

An accepted connection is relayed byte for byte, handshake included, to the
SDK's server, which listens on a random address of 127.0.0.0/8 and a free
port that only this process knows (a page would have to guess among ~10^11
address:port pairs to reach it directly; where the platform has only
127.0.0.1, on 127.0.0.1 and a free port). Decision: a relay instead of a
patched SDK, so the SDK stays a plain dependency.
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import secrets
import sys
import threading
from collections.abc import Iterable

from airo_mission.operator.listen import bind_listener, is_any
from airo_mission.printable import printable

__all__ = ["OriginGuard", "FOXGLOVE_APP_ORIGIN", "check_handshake", "private_loopback_address"]

FOXGLOVE_APP_ORIGIN = "https://app.foxglove.dev"
HANDSHAKE_MAX_BYTES = 16 * 1024
HANDSHAKE_TIMEOUT_S = 10.0
_CHUNK_BYTES = 64 * 1024
_LOOPBACK_NAMES = frozenset({"127.0.0.1", "localhost", "::1"})


def private_loopback_address() -> str:
    """A random 127.a.b.c (c >= 2): loopback on Linux, unguessable for a page scanning 127.0.0.1."""
    return f"127.{secrets.randbelow(256)}.{secrets.randbelow(256)}.{2 + secrets.randbelow(253)}"


def _normal_origin(origin: str) -> str:
    return origin.strip().rstrip("/").lower()


def _host_name(host_header: str) -> str:
    """``Host`` header -> host name without port (``[::1]:8765`` -> ``::1``)."""
    host = host_header.strip().lower()
    if host.startswith("["):
        return host[1:].partition("]")[0]
    return host.rpartition(":")[0] if host.count(":") == 1 else host


def _headers(head: bytes) -> dict[str, str] | None:
    """Header names (lower case) -> values of an HTTP request head; None when it is not one."""
    try:
        lines = head.decode("latin-1").split("\r\n")
    except UnicodeDecodeError:  # pragma: no cover - latin-1 decodes every byte
        return None
    if not lines or not lines[0].startswith("GET "):
        return None
    headers: dict[str, str] = {}
    for line in lines[1:]:
        name, sep, value = line.partition(":")
        if sep:
            headers[name.strip().lower()] = value.strip()
    return headers


def check_handshake(head: bytes, *, allowed_hosts: Iterable[str],
                    allowed_origins: Iterable[str]) -> tuple[int, str] | None:
    """None when the upgrade request may pass, else (HTTP status, reason)."""
    headers = _headers(head)
    if headers is None:
        return 400, "not a WebSocket handshake"
    hosts = {h.lower() for h in allowed_hosts}
    host = headers.get("host")
    if host is None or ("*" not in hosts and _host_name(host) not in hosts):
        return 400, f"Host {host!r} is not this server's address"
    origin = headers.get("origin")
    if origin is not None and _normal_origin(origin) not in {_normal_origin(o) for o in allowed_origins}:
        return 403, f"Origin {origin[:80]!r} is not allowed (docs/security.md; --foxglove-origin)"
    return None


class OriginGuard:
    """A listening socket (bound now) that relays checked handshakes to ``upstream`` (after ``start``)."""

    def __init__(self, host: str, port: int, *, allowed_origins: Iterable[str] = (FOXGLOVE_APP_ORIGIN,)) -> None:
        self.host = host
        self.sock = bind_listener(host, port, "--foxglove")
        self.sock.setblocking(False)
        self.port = int(self.sock.getsockname()[1])
        self.allowed_origins = tuple(allowed_origins)
        self.allowed_hosts = ("*",) if is_any(host) else tuple(sorted(_LOOPBACK_NAMES | {host.lower()}))
        #: what was refused, newest last (at most the last 100: a page may retry for ever)
        self.refused: collections.deque[tuple[int, str]] = collections.deque(maxlen=100)
        self._said: set[str] = set()  # reasons already said on stderr (each once, at most 20)
        self._upstream: tuple[str, int] | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._tasks: set[asyncio.Task[None]] = set()

    def start(self, upstream_host: str, upstream_port: int) -> None:
        """Serve in a background thread with its own event loop."""
        self._upstream = (upstream_host, upstream_port)
        ready = threading.Event()
        self._loop = loop = asyncio.new_event_loop()

        def serve() -> None:
            asyncio.set_event_loop(loop)
            server = loop.run_until_complete(asyncio.start_server(self._client, sock=self.sock))
            ready.set()
            try:
                loop.run_forever()
            finally:
                server.close()
                for task in list(self._tasks):
                    task.cancel()
                loop.run_until_complete(asyncio.gather(*self._tasks, return_exceptions=True))
                loop.close()

        self._thread = threading.Thread(target=serve, name="airo-foxglove-guard", daemon=True)
        self._thread.start()
        ready.wait(10.0)

    async def _client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        if task is not None:
            self._tasks.add(task)
        try:
            await self._relay(reader, writer)
        except (TimeoutError, OSError, asyncio.IncompleteReadError, asyncio.LimitOverrunError):
            pass
        finally:
            if task is not None:
                self._tasks.discard(task)
            writer.close()

    async def _relay(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        head = await asyncio.wait_for(self._read_head(reader), HANDSHAKE_TIMEOUT_S)
        refusal = check_handshake(head, allowed_hosts=self.allowed_hosts, allowed_origins=self.allowed_origins)
        if refusal is not None:
            self.refused.append(refusal)
            status, reason = refusal
            self._say(reason)
            body = (reason + "\n").encode()
            title = "Forbidden" if status == 403 else "Bad Request"
            writer.write(f"HTTP/1.1 {status} {title}\r\nContent-Type: text/plain; charset=utf-8\r\n"
                         f"Content-Length: {len(body)}\r\nConnection: close\r\n\r\n".encode() + body)
            await writer.drain()
            return
        assert self._upstream is not None
        up_reader, up_writer = await asyncio.open_connection(*self._upstream)
        try:
            up_writer.write(head)
            await asyncio.gather(self._pipe(reader, up_writer), self._pipe(up_reader, writer))
        finally:
            up_writer.close()

    def _say(self, reason: str) -> None:
        """One stderr line per distinct refusal, so an operator whose own Foxglove is refused sees why."""
        if reason in self._said or len(self._said) >= 20:
            return
        self._said.add(reason)
        print(f"airo-mission foxglove: refused a connection: {printable(reason)}", file=sys.stderr, flush=True)

    @staticmethod
    async def _read_head(reader: asyncio.StreamReader) -> bytes:
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = await reader.read(HANDSHAKE_MAX_BYTES - len(head))
            if not chunk:
                raise asyncio.IncompleteReadError(head, None)
            head += chunk
            if len(head) >= HANDSHAKE_MAX_BYTES and b"\r\n\r\n" not in head:
                raise asyncio.LimitOverrunError("handshake over 16 kB", len(head))
        return head

    @staticmethod
    async def _pipe(src: asyncio.StreamReader, dst: asyncio.StreamWriter) -> None:
        try:
            while chunk := await src.read(_CHUNK_BYTES):
                dst.write(chunk)
                await dst.drain()
        finally:
            with contextlib.suppress(OSError, RuntimeError):
                if dst.can_write_eof():
                    dst.write_eof()

    def stop(self) -> None:
        """Close the listener and every relayed connection (idempotent)."""
        loop, self._loop = self._loop, None
        if loop is not None and self._thread is not None:
            loop.call_soon_threadsafe(loop.stop)
            self._thread.join(5.0)
        with contextlib.suppress(OSError):
            self.sock.close()
