"""Foxglove live: the run's channels on a Foxglove WebSocket server (``--foxglove [PORT]``, foxglove-sdk).

Each bridge has its own ``foxglove.Context`` (never the SDK's global one), so
two runs in one process (tests, a campaign) do not mix their channels; the
server and the channels are closed when the run's command ends. The
channels are the ones of ``run.mcap`` (``/telemetry``, ``/events``,
``/state``, JSON with JSON schemas), so one Foxglove layout
(docs/foxglove-layout.json) serves the live run and its file. Live messages
carry the wall-clock time (Foxglove's live timeline is "now"); the file
carries the run's frame times. The raw CAN frames are not published: the CAN
backend keeps them in its own thread and log (``frames.blf``), and
``export-log`` gives them as candump text. The server binds 127.0.0.1 only:
the Foxglove protocol has no authentication (it is viewing only; no
service or parameter capability is offered, so nothing can be commanded).
"""

from __future__ import annotations

import sys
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
    row_message,
)
from airo_mission.telemetry.rows import TelemetryRow

__all__ = ["FoxgloveBridge", "DEFAULT_FOXGLOVE_PORT"]

DEFAULT_FOXGLOVE_PORT = 8765


class FoxgloveBridge:
    """A Foxglove WebSocket server with the run's channels; an observer (``row``/``event``)."""

    def __init__(self, port: int = DEFAULT_FOXGLOVE_PORT, *, name: str = "airo_mission",
                 host: str = "127.0.0.1") -> None:
        import foxglove

        self.context = foxglove.Context()
        self.channels: dict[str, Any] = {
            topic: foxglove.Channel(topic, schema=SCHEMAS[topic][1], context=self.context) for topic in TOPICS
        }
        try:
            self.server = foxglove.start_server(name=name, host=host, port=port, context=self.context)
        except (RuntimeError, OSError) as exc:
            self._close_channels()
            raise ConfigError(f"--foxglove {port}: cannot start the Foxglove server on {host}:{port} ({exc})") from None
        self.host = host
        self.port = int(self.server.port)
        self._state = StateTracker()
        self._telemetry = self.channels[TELEMETRY_TOPIC]
        self._closed = False

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def announce(self, out: TextIO | None = None) -> None:
        print(f"airo-mission foxglove: {self.url} (Foxglove: Open connection → Foxglove WebSocket)",
              file=out or sys.stderr, flush=True)

    def row(self, row: TelemetryRow) -> None:
        if not self._closed and self._telemetry.has_sinks():
            self._telemetry.log(encode(row_message(row)))

    def event(self, record: dict[str, Any]) -> None:
        if self._closed:
            return
        self.channels[EVENTS_TOPIC].log(encode(record))
        state = self._state.event(record)
        if state is not None:
            self.channels[STATE_TOPIC].log(encode(state))

    def _close_channels(self) -> None:
        for channel in self.channels.values():
            channel.close()

    def close(self) -> None:
        """Stop the server and close the channels (idempotent)."""
        if self._closed:
            return
        self._closed = True
        try:
            self.server.stop()
        finally:
            self._close_channels()
