"""The console's ASGI app (Starlette): the page, the state, the live stream, and commands with the token.

``create_app(source, token=...)`` builds one app per source (no module
globals). Viewing needs no token; commanding does:

- ``GET /`` the page (its script and style from ``/static/``, shipped in the package);
- ``GET /api/state`` (``?t=SECONDS`` for a finished run), ``GET /api/graph``, ``GET /api/history``;
- ``GET /api/events``: server-sent events, one JSON message per published row (~10 Hz) and per event;
- ``POST /api/commands`` with ``Authorization: Bearer TOKEN`` and ``{"command": NAME, "args": {...}}``:
  202 accepted, 409 refused (the body gives the reason; also when another operator holds control,
  and when the run ended before deciding it), 401 without or with a wrong token, 403 from
  another origin or for a finished run, 400 malformed, 413 too big (refused while reading: the body
  is never held past :data:`MAX_BODY_BYTES`), 415 not JSON, 422 unknown command or bad arguments,
  503 when a running run does not decide within :data:`DECISION_TIMEOUT_S`;
- ``POST /api/control`` with the token and ``{"action": "take" | "release"}``: the control lock
  (operator/control.py); the page's id comes in ``X-Airo-Client``.

Every response has a strict Content-Security-Policy (only this origin) and
the Host header must be one the server was bound for (DNS rebinding).
"""

from __future__ import annotations

import asyncio
import json
import math
import secrets
from collections.abc import AsyncIterator, Sequence
from importlib import resources
from typing import Any
from urllib.parse import urlsplit

from starlette.applications import Starlette
from starlette.middleware import Middleware
from starlette.middleware.trustedhost import TrustedHostMiddleware
from starlette.requests import Request
from starlette.responses import JSONResponse, Response, StreamingResponse
from starlette.routing import Route

from airo_mission.errors import ConfigError
from airo_mission.operator.control import console_holder

__all__ = ["create_app", "DECISION_TIMEOUT_S", "MAX_BODY_BYTES", "HEARTBEAT_S", "LOCAL_HOSTS"]

DECISION_TIMEOUT_S = 5.0
MAX_BODY_BYTES = 4096
HEARTBEAT_S = 10.0
LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1", "[::1]")
_STATIC = {"console.js": "text/javascript; charset=utf-8", "console.css": "text/css; charset=utf-8",
           "uPlot.iife.min.js": "text/javascript; charset=utf-8", "uPlot.min.css": "text/css; charset=utf-8"}
_HEADERS = {
    "Content-Security-Policy": "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
                               "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "Cache-Control": "no-store",
}


def _asset(name: str) -> bytes:
    return resources.files("airo_mission.operator.console").joinpath("static", name).read_bytes()


def _error(status: int, message: str, **extra: Any) -> JSONResponse:
    return JSONResponse({"error": message, **extra}, status_code=status, headers=_HEADERS)


class _TooBig(Exception):
    pass


async def _read_capped(request: Request, cap: int) -> bytes:
    """The body, refused (_TooBig) as soon as it passes ``cap`` bytes: a declared length or while streaming."""
    declared = request.headers.get("content-length")
    if declared is not None and declared.strip().isdigit() and int(declared) > cap:
        raise _TooBig(int(declared))
    chunks: list[bytes] = []
    size = 0
    async for chunk in request.stream():
        size += len(chunk)
        if size > cap:
            raise _TooBig(size)  # stop reading: the rest is never buffered
        chunks.append(chunk)
    return b"".join(chunks)


def _refused(command: Any, reason: str, **extra: Any) -> JSONResponse:
    return JSONResponse({"accepted": False, "command": command, "reason": reason, **extra},
                        status_code=409, headers=_HEADERS)


def _authorised(request: Request, token: str | None) -> Response | None:
    """None when the request may command (same origin, the run's token), else the refusal."""
    origin = request.headers.get("origin")
    if origin is not None and urlsplit(origin).netloc != request.headers.get("host"):
        return _error(403, f"cross-origin command refused (Origin {origin[:80]})")
    given = request.headers.get("authorization", "")
    scheme, _, value = given.partition(" ")
    if token is None or scheme.lower() != "bearer" or not secrets.compare_digest(value.strip(), token):
        why = "missing" if not given else "wrong"
        return JSONResponse({"error": f"{why} token: commands need 'Authorization: Bearer TOKEN' "
                             "(the token is printed with the console's URL at start)"},
                            status_code=401, headers={**_HEADERS, "WWW-Authenticate": "Bearer"})
    if request.headers.get("content-type", "").split(";")[0].strip().lower() != "application/json":
        return _error(415, "commands are JSON: Content-Type: application/json")
    return None


async def _json_body(request: Request, keys: set[str], required: str) -> dict[str, Any] | Response:
    """The body as a JSON object with only ``keys`` (``required`` among them), or the refusal."""
    try:
        body = await _read_capped(request, MAX_BODY_BYTES)
    except _TooBig as big:
        return _error(413, f"body of {big.args[0]}+ bytes is over {MAX_BODY_BYTES}")
    try:
        doc = json.loads(body)
    except (ValueError, RecursionError) as exc:
        return _error(400, f"body is not JSON ({str(exc)[:80]})")
    if not isinstance(doc, dict) or set(doc) - keys or required not in doc:
        shape = ", ".join(f'"{k}": …' for k in sorted(keys))
        return _error(400, f"body must be {{{shape}}} with \"{required}\"")
    return doc


async def _decision(source: Any, future: Any, command: Any) -> Response:
    """Wait for the runner's decision; a run that ends first gives a decided 409, never a 500."""
    wrapped = asyncio.wrap_future(future)
    deadline = asyncio.get_running_loop().time() + DECISION_TIMEOUT_S
    while True:
        try:
            result = await asyncio.wait_for(asyncio.shield(wrapped), 0.1)
            break
        except TimeoutError:
            if source.ended:
                try:  # the end may have decided it (the engine drains the queue): give that answer
                    result = await asyncio.wait_for(asyncio.shield(wrapped), 0.5)
                    break
                except TimeoutError:
                    return _refused(command, "the run ended before deciding this command")
            if asyncio.get_running_loop().time() > deadline:
                return _error(503, f"no decision within {DECISION_TIMEOUT_S:.0f} s: the run is not ticking")
        except Exception as exc:  # noqa: BLE001 - a future failed by the ending run: decided, not a 500
            if source.ended:
                return _refused(command, "the run ended before deciding this command")
            return _error(503, f"the run could not decide this command ({str(exc)[:80]})")
    body_out = {"accepted": result.accepted, "command": command, "reason": result.reason}
    return JSONResponse(body_out, status_code=202 if result.accepted else 409, headers=_HEADERS)


class _ConsoleRoutes:
    """One app's state (source, token, control lock, page) and one method per route.

    A class rather than closures inside :func:`create_app` so that each handler
    is its own small function (the complexity cap counts nested functions into
    their parent) while the app still has no module globals.
    """

    def __init__(self, source: Any, token: str | None) -> None:
        self.source = source
        self.token = token
        self.page = _asset("index.html")
        self.control = getattr(source, "control", None)

    async def index(self, request: Request) -> Response:
        return Response(self.page, media_type="text/html; charset=utf-8", headers=_HEADERS)

    async def favicon(self, request: Request) -> Response:
        return Response(status_code=204, headers=_HEADERS)  # no icon; a 404 would be a console error

    async def static(self, request: Request) -> Response:
        name = request.path_params["name"]
        if name not in _STATIC:
            return _error(404, f"no such file: /static/{name}")
        return Response(_asset(name), media_type=_STATIC[name], headers=_HEADERS)

    async def state(self, request: Request) -> Response:
        t_s = None
        raw = request.query_params.get("t")
        if raw is not None:
            try:
                t_s = float(raw)
            except ValueError:
                t_s = math.nan
            if not math.isfinite(t_s):
                return _error(400, f"t must be a number of seconds, got {raw[:40]!r}")
        return JSONResponse(self.source.state(t_s), headers=_HEADERS)

    async def graph(self, request: Request) -> Response:
        return JSONResponse(self.source.graph(), headers=_HEADERS)

    async def history(self, request: Request) -> Response:
        return JSONResponse(self.source.history(), headers=_HEADERS)

    async def events(self, request: Request) -> Response:
        return StreamingResponse(_stream(self.source), media_type="text/event-stream",
                                 headers={**_HEADERS, "X-Accel-Buffering": "no"})

    async def commands(self, request: Request) -> Response:
        source, control = self.source, self.control
        if source.read_only:
            return _error(403, "read-only: this is a finished run (airo-mission view); nothing can be commanded")
        refusal = _authorised(request, self.token)
        if refusal is not None:
            return refusal
        doc = await _json_body(request, {"command", "args"}, "command")
        if isinstance(doc, Response):
            return doc
        if source.ended:
            return _refused(doc["command"], "the run has ended")
        who = console_holder(request.headers.get("x-airo-client"))
        if control is not None and isinstance(doc["command"], str):
            held = control.check(who, doc["command"], doc.get("args") if isinstance(doc.get("args"), dict) else None)
            if held is not None:
                return _refused(doc["command"], held, control=control.doc())
        try:
            future = source.command(doc["command"], doc.get("args"))
        except ConfigError as exc:
            return _error(422, str(exc))
        return await _decision(source, future, doc["command"])

    async def take_control(self, request: Request) -> Response:
        control = self.control
        if self.source.read_only or control is None:
            return _error(403, "read-only: nothing to control here")
        refusal = _authorised(request, self.token)
        if refusal is not None:
            return refusal
        doc = await _json_body(request, {"action"}, "action")
        if isinstance(doc, Response):
            return doc
        who = console_holder(request.headers.get("x-airo-client"))
        if doc["action"] == "take":
            control.take(who)
        elif doc["action"] == "release":
            if not control.release(who):
                return _refused("release", f"you do not hold control ({control.holder or 'nobody'} does)")
        else:
            return _error(422, 'action must be "take" or "release"')
        return JSONResponse({"holder": control.holder, "you": who}, headers=_HEADERS)


def create_app(source: Any, *, token: str | None = None, allowed_hosts: Sequence[str] = LOCAL_HOSTS) -> Starlette:
    """The console app over ``source`` (live or replay); ``token`` is the run's command token."""
    r = _ConsoleRoutes(source, token)
    routes = [
        Route("/", r.index),
        Route("/favicon.ico", r.favicon),
        Route("/static/{name}", r.static),
        Route("/api/state", r.state),
        Route("/api/graph", r.graph),
        Route("/api/history", r.history),
        Route("/api/events", r.events),
        Route("/api/commands", r.commands, methods=["POST"]),
        Route("/api/control", r.take_control, methods=["POST"]),
    ]
    return Starlette(routes=routes, middleware=[Middleware(TrustedHostMiddleware, allowed_hosts=list(allowed_hosts))])


async def _stream(source: Any) -> AsyncIterator[str]:
    """Server-sent events: the state first, then every published message, heartbeats, the end."""
    q = source.subscribe()
    try:
        yield "retry: 2000\n\n"
        hello = json.dumps({"type": "state", "state": source.state()}, allow_nan=False)
        yield f"data: {hello}\n\n"
        while True:
            try:
                text = await asyncio.wait_for(q.get(), HEARTBEAT_S)
            except TimeoutError:
                yield ": heartbeat\n\n"
                continue
            if text is None:
                yield 'data: {"type": "end"}\n\n'
                return
            yield f"data: {text}\n\n"
    finally:
        source.unsubscribe(q)
