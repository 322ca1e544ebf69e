"""Foxglove live: the run's channels on a Foxglove WebSocket server (``--foxglove [PORT]``, foxglove-sdk).

Each bridge has its own ``foxglove.Context`` (never the SDK's global one), so
two runs in one process (tests, a campaign) do not mix their channels; the
server and the channels are closed when the run's command ends. The
channels are the ones of ``run.mcap`` (``/telemetry``, ``/events``,
``/state``, JSON with JSON schemas), so one Foxglove layout
(docs/foxglove-layout.json) serves the live run and its file. Live messages
carry the wall-clock time (Foxglove's live timeline is "now"); the file
carries the run's frame times. Over CAN the raw frames, received and sent,
go to ``/can/frames`` (id, data as hex, direction), published from the CAN
backend's receive thread as they pass. The Foxglove protocol has no
authentication (it is viewing only; no service or parameter capability is
offered, so nothing can be commanded), so the port the operator connects to
is an :class:`~airo_mission.operator.ws_guard.OriginGuard` on 127.0.0.1
unless a HOST is given: it refuses a handshake from another web page
(Origin) or for another name (Host) and relays the rest to the SDK's server
on a private loopback address.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable
from typing import Any, TextIO

from airo_mission.errors import ConfigError
from airo_mission.telemetry.channels import (
    EVENTS_TOPIC,
    SCHEMAS,
    STATE_TOPIC,
    TELEMETRY_TOPIC,
    TOPICS,
    StateTracker,
    encode,
    row_json,
)
from airo_mission.telemetry.rows import TelemetryRow

__all__ = ["FoxgloveBridge", "DEFAULT_FOXGLOVE_PORT", "CAN_FRAMES_TOPIC"]

DEFAULT_FOXGLOVE_PORT = 8765
CAN_FRAMES_TOPIC = "/can/frames"
CAN_FRAME_SCHEMA: dict[str, Any] = {
    "type": "object",
    "title": "a raw CAN frame of the AIRo-5.2 protocol (docs/can-protocol.md)",
    "properties": {
        "t_s": {"type": "number", "description": "bus time stamp [s]"},
        "id": {"type": "integer", "description": "arbitration id"},
        "data": {"type": "string", "description": "payload, hex"},
        "dir": {"type": "string", "enum": ["rx", "tx"], "description": "robot to host (rx) or host to robot"},
    },
}


class FoxgloveBridge:
    """A Foxglove WebSocket server with the run's channels; an observer (``row``/``event``)."""

    def __init__(self, port: int = DEFAULT_FOXGLOVE_PORT, *, name: str = "airo_mission",
                 host: str = "127.0.0.1", allowed_origins: Iterable[str] = ()) -> None:
        import foxglove

        from airo_mission.operator.ws_guard import FOXGLOVE_APP_ORIGIN, OriginGuard

        self.guard = OriginGuard(host, port, allowed_origins=(FOXGLOVE_APP_ORIGIN, *allowed_origins))
        self.context = foxglove.Context()
        self.channels: dict[str, Any] = {
            topic: foxglove.Channel(topic, schema=SCHEMAS[topic][1], context=self.context) for topic in TOPICS
        }
        try:
            self.server, inner_host = self._start_inner(foxglove, name)
        except (RuntimeError, OSError) as exc:
            self._close_channels()
            self.guard.stop()
            raise ConfigError(f"--foxglove {port}: cannot start the Foxglove server ({exc})") from None
        self.guard.start(inner_host, int(self.server.port))
        self.host = host
        self.port = self.guard.port
        self._state = StateTracker()
        self._telemetry = self.channels[TELEMETRY_TOPIC]
        self._closed = False

    def _start_inner(self, foxglove: Any, name: str) -> tuple[Any, str]:
        """The SDK's server on a random 127/8 address (127.0.0.1 where only that one exists), a free port."""
        from airo_mission.operator.ws_guard import private_loopback_address

        inner = private_loopback_address()
        try:
            return foxglove.start_server(name=name, host=inner, port=0, context=self.context), inner
        except (RuntimeError, OSError):
            return foxglove.start_server(name=name, host="127.0.0.1", port=0, context=self.context), "127.0.0.1"

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.host in ("0.0.0.0", "::") else self.host
        host = f"[{host}]" if ":" in host else host
        return f"ws://{host}:{self.port}"

    def announce(self, out: TextIO | None = None) -> None:
        print(f"airo-mission foxglove: {self.url} (Foxglove: Open connection → Foxglove WebSocket)",
              file=out or sys.stderr, flush=True)

    def row(self, row: TelemetryRow) -> None:
        if not self._closed and self._telemetry.has_sinks():
            self._telemetry.log(row_json(row))

    def event(self, record: dict[str, Any]) -> None:
        if self._closed:
            return
        self.channels[EVENTS_TOPIC].log(encode(record))
        state = self._state.event(record)
        if state is not None:
            self.channels[STATE_TOPIC].log(encode(state))

    def attach_backend(self, backend: Any) -> None:
        """Publish a CAN backend's raw frames on ``/can/frames`` (other backends have none)."""
        add = getattr(backend, "add_frame_listener", None)
        if add is None or self._closed:
            return
        import foxglove

        channel = foxglove.Channel(CAN_FRAMES_TOPIC, schema=CAN_FRAME_SCHEMA, context=self.context)
        self.channels[CAN_FRAMES_TOPIC] = channel

        def publish(msg: Any) -> None:
            if not self._closed and channel.has_sinks():
                channel.log(encode({"t_s": float(msg.timestamp), "id": int(msg.arbitration_id),
                                    "data": bytes(msg.data).hex(), "dir": "rx" if msg.is_rx else "tx"}))

        add(publish)

    def _close_channels(self) -> None:
        for channel in self.channels.values():
            channel.close()

    def close(self) -> None:
        """Stop the server and close the channels (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            self.guard.stop()
            self.server.stop()
        finally:
            self._close_channels()
