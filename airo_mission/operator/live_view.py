"""The terminal live view of a run (rich), its keys, and the plain status lines without a terminal.

Both are drawn from the runner's idle hook, between ticks, in the tick
loop's own thread: no drawing thread competes with the control loop for the
interpreter, and on the wall clock a frame is drawn only when at least
:data:`MIN_IDLE_S` is left before the next tick. The view shows what the
engine decided from sensor frames (the newest telemetry row, the run state,
the events, the pipe map of :mod:`.run_map`), never simulator ground truth, and refreshes at
:data:`REFRESH_S`. Keys put commands on the session's queue (source
``keyboard``); the runner decides them at its next tick like any other
channel. Ctrl-C still stops the run (the terminal keeps its signal keys).
"""

from __future__ import annotations

import os
import select
import sys
import time
from typing import Any

from rich.console import Console, Group
from rich.live import Live
from rich.panel import Panel
from rich.table import Table
from rich.text import Text

from airo_mission.engine.clock import WallClock
from airo_mission.errors import AiroMissionError
from airo_mission.operator.control import KEYBOARD, ControlLock
from airo_mission.operator.run_map import EventLog, RunMap
from airo_mission.operator.snapshot import Snapshot

__all__ = ["KEYS", "LiveView", "REFRESH_S", "MIN_IDLE_S", "JOG_STEP_M"]

REFRESH_S = 0.25
MIN_IDLE_S = 0.010
#: One press of a jog key moves this far.
JOG_STEP_M = 0.05

#: key → (command, args, label)
KEYS: dict[str, tuple[str, dict[str, Any], str]] = {
    "h": ("hold", {}, "hold"),
    "r": ("resume", {}, "resume"),
    "s": ("switch", {}, "switch now"),
    "t": ("retry", {}, "retry"),
    "k": ("skip", {}, "skip step"),
    "a": ("abort", {}, "abort"),
    "b": ("brake", {}, "BRAKE"),
    "-": ("jog", {"distance_m": -JOG_STEP_M}, f"jog −{JOG_STEP_M * 100:.0f} cm"),
    "+": ("jog", {"distance_m": JOG_STEP_M}, f"jog +{JOG_STEP_M * 100:.0f} cm"),
}
#: the key that takes control back from a console session (docs/operating.md, "One commander at a time")
CONTROL_KEY = "c"


class _Paced:
    """Draw at most every REFRESH_S of wall time, and on the wall clock only with idle time left."""

    def __init__(self, runner: Any) -> None:
        self.runner = runner
        self.realtime = isinstance(runner.clock, WallClock)
        self.last = 0.0

    def due(self, next_tick_s: float) -> bool:
        now = time.monotonic()
        if now - self.last < REFRESH_S:
            return False
        if self.realtime and next_tick_s - self.runner.clock.now() < MIN_IDLE_S:
            return False
        self.last = now
        return True


class LiveView:
    """rich live view on the terminal, with keys for the operator commands."""

    def __init__(
        self, session: Any, snapshot: Snapshot, *, keys: bool = True, console: Console | None = None,
        run_map: RunMap | None = None, event_log: EventLog | None = None, control: ControlLock | None = None,
    ) -> None:
        self.session, self.snapshot = session, snapshot
        self.console = console or Console(stderr=True)
        self.keys = keys
        self.run_map = run_map
        self.event_log = event_log
        self.control = control
        self._live: Live | None = None
        self._paced: _Paced | None = None
        self._fd: int | None = None
        self._saved: Any = None
        self.message = ""

    # ------------------------------------------------------------- lifecycle
    def __enter__(self) -> LiveView:
        if self.keys and sys.stdin.isatty():
            import termios
            import tty

            self._fd = sys.stdin.fileno()
            self._saved = termios.tcgetattr(self._fd)
            tty.setcbreak(self._fd)  # keys without Enter; Ctrl-C still sends SIGINT
            if self.control is not None:
                self.control.take(KEYBOARD)  # the person at the terminal starts with control
        self._live = Live(self._render(), console=self.console, auto_refresh=False, transient=False)
        self._live.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        try:
            if self._live is not None:
                self._live.update(self._render(), refresh=True)
                self._live.stop()
        finally:
            if self._fd is not None:
                import termios

                termios.tcsetattr(self._fd, termios.TCSADRAIN, self._saved)

    # ------------------------------------------------------------- per idle
    def idle(self, next_tick_s: float) -> None:
        if self._fd is not None:
            self._read_keys()
        if self._paced is None:
            self._paced = _Paced(self.session.runner)
        if self._live is not None and self._paced.due(next_tick_s):
            self._live.update(self._render(), refresh=True)

    def _read_keys(self) -> None:
        assert self._fd is not None
        while select.select([self._fd], [], [], 0)[0]:
            data = os.read(self._fd, 32).decode("utf-8", "replace")
            if not data:
                return
            for ch in data:
                self.press(ch)

    def press(self, key: str) -> None:
        """One key: its command goes on the queue (an unknown key says which keys there are)."""
        if key == CONTROL_KEY and self.control is not None:
            taken = self.control.take(KEYBOARD)
            self.message = "control: taken by the keyboard" if taken else "control: the keyboard has it already"
            return
        entry = KEYS.get("+" if key == "=" else key)
        if entry is None:
            self.message = f"key {key!r}: " + ", ".join(f"{k} {label}" for k, (_, _, label) in KEYS.items())
            return
        name, args, label = entry
        if self.control is not None:
            refused = self.control.check(KEYBOARD, name, args)
            if refused is not None:
                self.message = f"{label}: refused: {refused} (key {CONTROL_KEY})"
                return
        try:
            self.session.command(name, dict(args), source="keyboard")
            self.message = f"{label}: sent"
        except AiroMissionError as exc:
            self.message = f"{label}: {exc}"

    # ------------------------------------------------------------- drawing
    def _title(self) -> str:
        mark = self.run_map.backend_mark if self.run_map is not None else ""
        return f"airo-mission live — {mark}" if mark else "airo-mission live"

    def _map_rows(self, info: Table, row: Any) -> None:
        """Chainage beside odometry, the next feature, the end of the step, an inspect stop."""
        if self.run_map is None:
            return
        view = self.run_map.view(row)
        chainage = view["chainage_m"]
        datum = f" (datum {view['datum']})" if view["datum"] else " from the entry"
        info.add_row("chainage", "—" if chainage is None else f"{chainage:.3f} m{datum}")
        nxt = view["next_feature"]
        info.add_row("next", Text(nxt["text"] if nxt else "no bend or tee ahead"))
        end = view["step_end"]
        if end is not None:
            info.add_row("step end", Text(end["text"]))
        stop = view["inspect"]
        if stop is not None:
            code = f" [{stop['code']}]" if stop["code"] else ""
            note = f" — {stop['note']}" if stop["note"] else ""
            held = " (held: the dwell waits)" if stop["held"] else ""
            info.add_row("inspect", Text(f"{stop['label']}{code}{note}   dwell {stop['remaining_s']:.1f} s left "
                                         f"of {stop['dwell_s']:g} s{held}", style="bold"))

    def _state_rows(self, info: Table, state: Any, row: Any) -> None:
        snap, runner = self.snapshot, self.session.runner
        step = state.step
        where = (f"step {step} {snap.kinds[step]}" if step is not None and 0 <= step < len(snap.kinds)
                 else state.machine_state)
        info.add_row("mission", snap.mission + (f"  — {snap.result}" if snap.result else ""))
        info.add_row("step", f"{where}{' / ' + state.phase if state.phase else ''}   attempt {state.attempt}")
        info.add_row("time / odometry", f"{row.t_s:.2f} s   {row.odometry_m:.3f} m driven (odometry)")
        self._map_rows(info, row)
        target = f" (θ3d {row.theta3d_deg:+.1f}°)" if row.mode == "ANGLE" else ""
        info.add_row("mode", Text(f"{row.mode}   τ3 {row.tau3_nm:+.2f} Nm (τ3d {row.tau3d_nm:+.2f})   "
                                  f"θ3 {row.theta3_deg:+.1f}°{target}   v {row.speed_mps:.3f} m/s"))
        info.add_row("detector", Text(snap.signal()))
        info.add_row("held", Text(state.hold_reason, style="bold yellow") if state.held else Text("no"))
        info.add_row("faults", Text(snap.fault, style="bold red") if snap.fault else Text("none"))
        info.add_row("overruns", str(runner.clock.overruns))
        info.add_row("last command", Text(snap.last_command or "—"))

    def _keys_panel(self) -> Panel:
        runner = self.session.runner
        keys = Table(show_header=False, box=None, padding=(0, 1))
        keys.add_column(style="bold cyan")
        keys.add_column()
        allowed = runner.availability() if runner is not None else {}
        for key, (name, _, label) in KEYS.items():
            why = allowed.get(name, "not running")
            keys.add_row(Text(key), Text(label) if why is None else Text(f"{label} — {why}", style="dim"))
        title = "keys"
        if self.control is not None:
            holder = self.control.holder or "nobody"
            keys.add_row(Text(CONTROL_KEY), Text(f"take control (now: {holder})"))
            title = f"keys — control: {'you' if holder == KEYBOARD else holder}"
        return Panel(keys, title=title)

    def _render(self) -> Any:
        snap, runner = self.snapshot, self.session.runner
        state = runner.state if runner is not None else None
        row = snap.last_row
        info = Table.grid(padding=(0, 2))
        info.add_column(style="bold")
        info.add_column()
        if state is None or row is None:
            info.add_row("mission", f"{snap.mission}: starting")
        else:
            self._state_rows(info, state, row)
        lines = list(self.event_log.lines) if self.event_log is not None else list(snap.log)
        parts: list[Any] = [info, self._keys_panel(), Panel(Text("\n".join(lines)), title="events")]
        if self.message:
            parts.append(Text(self.message, style="italic"))
        return Panel(Group(*parts), title=self._title())
