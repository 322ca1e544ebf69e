"""How a run ends other than by its state machine: a fault, a signal, the operator's brake.

A part of :class:`~airo_mission.engine.runner.Runner` (a mixin in its own
module): BRAKE goes out first (then the backend's own safe stop), and only
then is anything recorded, so a recorder that cannot write never delays the
brake; the events of the ending go to every observer even if one of them
fails.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from airo_mission.backends.base import BRAKE, Command
from airo_mission.exit_codes import ExitCode

__all__ = ["Stopping"]


class Stopping:
    """Faults, interrupts and the operator's brake (see the module docstring)."""

    # provided by the Runner
    state: Any
    backend: Any
    machine: Any
    model: Any
    steps: Any
    plan: Any
    stop: Any
    ctx: Any
    _active: Any
    _ending: bool
    last_command: Command | None
    _emit: Callable[[str, dict[str, Any]], None]
    _emit_run_ended: Callable[[], None]

    def _safe_stop(self) -> None:
        """BRAKE now, then the backend's own safe stop; best effort, never raises."""
        try:
            self.backend.send(BRAKE)
            self.last_command = BRAKE
        except Exception as exc:  # noqa: BLE001 - already stopping; record and go on
            self._emit("brake_send_failed", {"error": f"{type(exc).__name__}: {exc}"})
        try:
            self.backend.safe_stop()
        except Exception as exc:  # noqa: BLE001
            self._emit("safe_stop_failed", {"error": f"{type(exc).__name__}: {exc}"})

    def _end_abnormally(self, result: str, kind: str, reason: str, exit_code: int) -> None:
        st = self.state
        self._ending = True
        self._safe_stop()  # the brake goes out before anything is recorded
        source, index = self.model.state, st.step
        if index is not None:
            step = self.steps[index]
            self._emit("step_ended", {"step": index, "kind": self.plan.kinds[index], "result": result,
                                      "reason": f"{kind}: {reason}", "attempts": step.attempt})
        event = {"faulted": "fault", "interrupted": "interrupted"}.get(result, kind)  # or operator_brake
        self._emit(event, {"kind": kind, "state": source, "reason": reason})
        self.machine.set_state(result, model=self.model)
        st.machine_state = result
        self._emit("transition", {"trigger": kind, "from": source, "to": result, "reason": reason})
        self._active = None
        st.step = st.phase = None
        st.result, st.reason, st.exit_code = result, f"{kind}: {reason}", exit_code
        self._emit_run_ended()

    def fault(self, kind: str, reason: str) -> None:
        self._end_abnormally("faulted", kind, reason, int(ExitCode.FAULT))

    def interrupt(self) -> None:
        name = "SIGTERM" if self.stop.exit_code == ExitCode.SIGTERM else "SIGINT"
        self._end_abnormally("interrupted", name.lower(), f"stopped by {name}", self.stop.exit_code)
