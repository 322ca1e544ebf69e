"""Frameless ticks: a tick whose ``read()`` raised :class:`BackendError` (a lost frame, a link down).

Kept out of :mod:`.runner` so the loop stays readable; see docs/engine.md,
"Faults and stops".
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from airo_mission.errors import BackendError

if TYPE_CHECKING:
    from airo_mission.engine.runner import Runner

__all__ = ["frameless_tick"]


def frameless_tick(runner: Runner, error: BackendError) -> bool:
    """A tick whose read() failed: no new frame. Tolerated until ``sensor_timeout_s`` has passed.

    The step is not updated (it must not act on old data); the last command
    goes out again (best effort: a send error is tolerated too, the robot's
    watchdog is the backstop) and the last telemetry row is repeated, so a
    frameless tick is a row with the previous row's ``t_s`` and values.
    ``frames_lost`` / ``frames_resumed`` events bracket the gap. Before the
    first frame there is nothing to hold: the error is a backend fault.
    """
    if runner.last_row is None or runner.last_command is None:
        raise error
    runner.safety.check_no_frame(runner.clock.now(), str(error))
    if runner.frameless_ticks == 0:
        runner.emit("frames_lost", {"error": str(error)})
    runner.frameless_ticks += 1
    try:
        runner.backend.send(runner.last_command)
    except BackendError as exc:
        runner.emit("command_resend_failed", {"error": str(exc)})
    runner.recorder.row(runner.last_row)
    runner.ticks += 1
    return True
