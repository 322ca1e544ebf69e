"""The web operator console: one page over a live session (``--console``) or a finished run (``view``).

``app.create_app(source)`` is the Starlette app (no module globals; the
source is a :class:`~airo_mission.operator.console.live.LiveSource` or a
:class:`~airo_mission.operator.console.replay.ReplaySource`);
``server.ConsoleServer`` runs it with uvicorn in a background thread. The
HTTP API and its security are in docs/operating.md and docs/security.md.
"""

__all__: list[str] = []
