"""The full operator-command sweep: every command at every 5th tick of every example mission (issue 24).

For each point (mission, tick ``k`` = 0, 5, 10, ... and the last of the mission's run, command of :data:`COMMANDS`)
the sweep checks what ``tests/test_operator_property.py`` states: sent at that tick (an operator
script, at the run time of tick ``k``), the command never causes a fault the run without it does
not have, never lets ``|tau3|`` exceed ``safety.max_joint_torque_nm``, is decided (its first
entries), and when every entry is refused the run is the one without the command (telemetry byte
for byte, events but the decisions).

One run per point would be ~57 000 runs (long-main is 17 000 ticks a run). Two facts make it
affordable, without changing what is checked:

- **Refusals do not change the run.** A command's decision at tick ``k`` depends only on the state
  at ``k``, which is the baseline's as long as every earlier command was refused (or was a
  ``note``: recorded, nothing else). So one *line* per (mission, command, range of ticks) carries
  every refused point of the range (and every ``note``) at once, and its whole telemetry and its
  events but the decisions must equal the baseline's: that proves all of them left the run as it
  was (and so none faulted or over-torqued). Each point's decision is predicted in the line with
  the engine's own :func:`~airo_mission.engine.operator.refusal` on the desk's view of that tick,
  and the line's recorded decisions must be those predictions.
- **An accepted command's run shares its prefix with the line.** When a point's entry would be
  accepted, the line forks (``os.fork``) inside the runner's poll of the operator script at that
  tick: the child is exactly a fresh run with that one command (the same state, the same seeded
  generators, the same script object) and runs to its end alone; the line does not take the
  command and goes on. A brake or an abort ends the child at once; a hold needs the remainder.
  ``fresh_equivalent`` (run by the test on samples) checks a child against a fresh ``execute``.

Work is split into units (mission, command, tick range), run by a pool of forked workers; every
point's result is independent of the split and of the number of workers (output sorted).

Usage: ``python bench/sweep_operator.py [--workers N] [--missions A,B] [--stride 5] [--points]``
prints one JSON document: runs (lines, forked children, baselines), ticks simulated, per command
accepted/refused counts, problems, cpu_s, wall_s, workers, load.
"""

from __future__ import annotations

import argparse
import functools
import gc
import json
import multiprocessing
import os
import pickle
import resource
import select
import signal
import sys
import time
import traceback
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from airo_mission.engine.operator import OperatorCommand, parse_command, refusal
from airo_mission.engine.operator_script import OperatorScript, ScriptEntry
from airo_mission.engine.runner import Runner
from airo_mission.engine.session import RunResult, Session, execute
from airo_mission.engine.view import fold
from airo_mission.mission.loader import LoadedMission, load_mission
from airo_mission.telemetry.rows import without_run_columns

ROOT = Path(__file__).resolve().parent.parent
MISSIONS = sorted((ROOT / "missions").glob("*.yaml"))
STRIDE = 5
#: name → the script entries (seconds after the tick, command, args)
COMMANDS: dict[str, list[tuple[float, str, dict[str, Any]]]] = {
    "brake": [(0.0, "brake", {})],
    "abort": [(0.0, "abort", {})],
    "skip": [(0.0, "skip", {})],
    "retry": [(0.0, "retry", {})],
    "switch": [(0.0, "switch", {})],
    "hold": [(0.0, "hold", {}), (1.0, "resume", {})],
    "hold-jog": [(0.0, "hold", {}), (0.05, "jog", {"distance_m": -0.05}), (3.0, "resume", {})],
    "resume": [(0.0, "resume", {})],
    "jog": [(0.0, "jog", {"distance_m": -0.05})],
    "note": [(0.0, "note", {"text": "property test"})],
}
#: commands that, accepted, only record themselves (docs/operating.md): the line carries them too
NO_EFFECT = frozenset({"note"})
#: fields that differ between two runs of the same thing (the wall clock, the run's random id)
PER_RUN = ("started_utc", "ended_utc", "run_id")
#: grid ticks per unit (a unit's line runs the whole mission once; its children the remainders)
UNIT_POINTS = 120
#: a forked run that says nothing for this long is stuck (a lock another thread held at the fork): killed [s]
CHILD_TIMEOUT_S = 300.0


def script_for(at_s: float, name: str) -> OperatorScript:
    """The operator script of one point: ``name``'s entries from run time ``at_s``."""
    return OperatorScript([(ScriptEntry(at_s=at_s + dt, command=c, args=a), parse_command(c, a, "script"))
                           for dt, c, a in COMMANDS[name]])


def quiet(events: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """The events but the operator's decisions, without the fields that differ from run to run."""
    return [{k: v for k, v in e.items() if k not in PER_RUN} for e in events if e["event"] != "operator_command"]


class Peak:
    """Row observer: the largest ``|tau3|`` of the run [Nm] (a NaN never counts)."""

    def __init__(self) -> None:
        self.nm = 0.0

    def row(self, row: Any) -> None:
        v = abs(row.tau3_nm)
        if v > self.nm:
            self.nm = v


@dataclass
class Baseline:
    """The mission's run without commands: what every point is compared with."""

    loaded: LoadedMission
    result: RunResult
    peak_nm: float

    @property
    def ticks(self) -> int:
        return len(self.result.telemetry_lines) - 1

    @functools.cached_property
    def lines(self) -> list[str]:
        """The telemetry lines without the run's own columns (what another run of it has byte for byte)."""
        return without_run_columns(self.result.telemetry_lines)

    @functools.cached_property
    def quiet_events(self) -> list[dict[str, Any]]:
        return quiet(self.result.events)

    def same(self, result: RunResult) -> bool:
        """``result`` is this run: the same telemetry (but the run id) and events (but the decisions)."""
        return without_run_columns(result.telemetry_lines) == self.lines and quiet(result.events) == self.quiet_events

    @functools.cached_property
    def fault_kinds(self) -> frozenset[str]:
        return frozenset(i.kind for i in fold(self.result.events).faults)


@functools.cache
def baseline(path: str) -> Baseline:
    loaded = load_mission(path)
    peak = Peak()
    return Baseline(loaded, execute(loaded, record=False, observers=[peak]), peak.nm)


@dataclass
class Point:
    """One (tick, command) of a unit, and what became of it."""

    tick: int
    name: str
    at_s: float
    script: OperatorScript
    left: int
    #: the first entries' decisions (accepted, reason), as the line predicted and recorded them
    decisions: list[tuple[bool, str]] = field(default_factory=list)
    forked: bool = False
    problems: list[str] = field(default_factory=list)
    #: a forked child's telemetry lines and events (only when asked: ``keep``)
    kept: tuple[list[str], list[dict[str, Any]]] | None = None

    @property
    def where(self) -> str:
        return f"{self.name} at tick {self.tick} ({self.at_s:.2f} s)"

    def record(self) -> dict[str, Any]:
        accepted, reason = self.decisions[0] if self.decisions else (None, "never decided")
        return {"tick": self.tick, "command": self.name, "at_s": round(self.at_s, 6), "accepted": accepted,
                "reason": reason, "forked": self.forked, "problems": self.problems}


class LineScript:
    """The line's operator script (polled by the runner each tick, like an OperatorScript): see the module."""

    def __init__(self, name: str, ticks: Iterable[int], base: Baseline, keep: frozenset[int] = frozenset()) -> None:
        self.name = name
        self.ticks = set(ticks)
        self.base = base
        self.keep = keep
        self.runner: Runner | None = None
        self.session: Session | None = None
        self.points: list[Point] = []
        self.live: list[Point] = []
        #: what the line handed the runner, in order: (point, command, predicted reason or None)
        self.handed: list[tuple[Point, OperatorCommand, str | None]] = []
        #: in a forked child: its point, the pipe to the line, how many events there were at the fork
        self.child: Point | None = None
        self._pipe = -1
        self._events_at_fork = 0
        self.forks = 0
        self.child_ticks = 0

    def poll(self, run_t_s: float, distance_m: float) -> list[OperatorCommand]:
        if self.child is not None:
            return self.child.script.poll(run_t_s, distance_m)
        assert self.runner is not None
        k = self.runner.state.tick
        if k in self.ticks:
            p = Point(k, self.name, run_t_s, script_for(run_t_s, self.name), len(COMMANDS[self.name]))
            self.points.append(p)
            self.live.append(p)
        out: list[OperatorCommand] = []
        for p in list(self.live):
            due = p.script.poll(run_t_s, distance_m)
            if not due:
                continue
            p.left -= len(due)
            if p.left == 0:
                self.live.remove(p)
            view = self.runner.desk.view()
            reasons = [refusal(c, view) for c in due]
            if all(r is not None for r in reasons) or p.name in NO_EFFECT:
                self._hand(p, due, reasons, out)
                continue
            if p in self.live:
                self.live.remove(p)
            if self._fork(p):
                return due  # the child: a fresh run with this point's command alone, from here on
        return out

    def _hand(self, p: Point, due: list[OperatorCommand], reasons: list[str | None],
              out: list[OperatorCommand]) -> None:
        for c, r in zip(due, reasons, strict=True):
            p.decisions.append((r is None, r or ""))
            self.handed.append((p, c, r))
            out.append(c)

    def _fork(self, p: Point) -> bool:
        """Fork here; True in the child (which becomes ``p``'s run), False in the line once the child is done."""
        assert self.session is not None and self.session.recorder is not None
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(r)
            gc.disable()  # a short life: no collections (and no copy of the line's pages they would touch)
            self.child, self._pipe, self._events_at_fork = p, w, len(self.session.recorder.events)
            return True
        os.close(w)
        data = _read_child(r, pid)
        _pid, status = os.waitpid(pid, 0)
        self.forks += 1
        p.forked = True
        if status != 0 or not data:
            p.problems.append(f"{p.where}: the forked run died or hung (status {status})")
            return False
        got = pickle.loads(data)
        p.decisions, p.problems, p.kept = got["decisions"], got["problems"], got["kept"]
        self.child_ticks += got["ticks"] - p.tick
        return False

    def child_done(self, result: RunResult, peak_nm: float) -> None:
        """In the child, after its run: the checks of its point, sent to the line; the process ends here."""
        p = self.child
        assert p is not None
        try:
            decided = [e for e in result.events[self._events_at_fork:] if e["event"] == "operator_command"]
            p.decisions += [(bool(e["accepted"]), str(e["reason"])) for e in decided]  # the line's first
            p.problems = point_problems(self.base, p, result, peak_nm)
            kept = (result.telemetry_lines, result.events) if p.tick in self.keep else None
            out = pickle.dumps({"decisions": p.decisions, "problems": p.problems, "kept": kept,
                                "ticks": len(result.telemetry_lines) - 1})
        except BaseException:  # noqa: BLE001 - the line must hear of it, whatever it is
            out = pickle.dumps({"decisions": [], "problems": [f"{p.where}: {traceback.format_exc(limit=3)}"],
                                "kept": None, "ticks": p.tick})
        with os.fdopen(self._pipe, "wb") as pipe:
            pipe.write(out)
        os._exit(0)


def _read_child(fd: int, pid: int) -> bytes:
    """Everything the child writes to ``fd`` (b"" if it is silent for :data:`CHILD_TIMEOUT_S`: then it is killed)."""
    chunks: list[bytes] = []
    with os.fdopen(fd, "rb", buffering=0) as pipe:
        while True:
            ready, _w, _x = select.select([pipe], [], [], CHILD_TIMEOUT_S)
            chunk = pipe.read(1 << 16) if ready else None
            if chunk is None:
                os.kill(pid, signal.SIGKILL)
                return b""
            if not chunk:
                return b"".join(chunks)
            chunks.append(chunk)


def point_problems(base: Baseline, p: Point, result: RunResult, peak_nm: float) -> list[str]:
    """What goes wrong in one point's run (empty: nothing)."""
    found = []
    new = sorted({i.text for i in fold(result.events).faults if i.kind not in base.fault_kinds})
    if new:
        found.append(f"{p.where}: new fault {new} ({result.summary['reason']})")
    limit = base.loaded.mission.safety.max_joint_torque_nm
    if peak_nm > limit:
        found.append(f"{p.where}: joint torque {peak_nm:.2f} Nm over the {limit} Nm limit")
    if len(p.decisions) < sum(1 for dt, _c, _a in COMMANDS[p.name] if dt == 0.0):
        found.append(f"{p.where}: never decided")
    elif not any(a for a, _r in p.decisions):
        if not base.same(result):
            found.append(f"{p.where}: refused ({p.decisions[0][1]}) but the run changed")
    return found


def run_line(path: str, name: str, ticks: Iterable[int], keep: frozenset[int] = frozenset(),
             ) -> tuple[LineScript, RunResult, float]:
    """One line of a mission: ``name`` at each of ``ticks`` (forking where accepted); its script, result, peak."""
    base = baseline(path)
    script = LineScript(name, ticks, base, keep)
    peak = Peak()
    session = Session(base.loaded, record=False, observers=[peak], operator_script=script)  # type: ignore[arg-type]
    runner = session.build()
    script.runner, script.session = runner, session
    # Session.run but for its watchdog thread (simulated time, nobody stops the run; a fork must not copy a
    # process with a second thread in it)
    runner.run()
    result = session._close(runner)
    if script.child is not None:
        script.child_done(result, peak.nm)
    return script, result, peak.nm


def line_problems(script: LineScript, result: RunResult, peak_nm: float) -> list[str]:
    """The line's own checks: it equals the baseline, and its decisions are the predicted ones."""
    base, found = script.base, []
    row = _first_change(result, base)
    if row is not None:
        found += attribute(script, row)
    decided = [e for e in result.events if e["event"] == "operator_command"]
    for (p, c, r), e in zip(script.handed, decided, strict=False):
        if (e["command"], bool(e["accepted"])) != (c.name, r is None) or (r is not None and e["reason"] != r):
            found.append(f"{p.where}: {c.name} predicted {r or 'accepted'}, decided {e['reason'] or 'accepted'}")
    if len(decided) != len(script.handed):
        found.append(f"{script.name}: {len(script.handed)} commands handed, {len(decided)} decided")
    limit = base.loaded.mission.safety.max_joint_torque_nm
    if peak_nm > limit:
        found.append(f"{script.name}: the line's joint torque {peak_nm:.2f} Nm over the {limit} Nm limit")
    return found


def _first_change(result: RunResult, base: Baseline) -> int | None:
    """The first tick at which the line's telemetry or events leave the baseline's (None: they never do)."""
    lines, events = without_run_columns(result.telemetry_lines), quiet(result.events)
    base_events = base.quiet_events
    if lines == base.lines and events == base_events:
        return None
    row = next((i - 1 for i, (a, b) in enumerate(zip(lines, base.lines, strict=False)) if a != b),
               min(len(lines), len(base.lines)) - 1)
    event = next((e for e, b in zip(events, base_events, strict=False) if e != b), None)
    if event is not None:  # the tick of the first event that differs: the first row at or after its time
        t_rows = [float(line.split(",", 1)[0]) for line in base.result.telemetry_lines[1:]]
        row = min(row, next((k for k, t in enumerate(t_rows) if t >= float(event["t_s"])), row))
    return max(row, 0)


def attribute(script: LineScript, tick: int, tries: int = 5) -> list[str]:
    """The line left the baseline at ``tick``: which carried point did it (each of the last ``tries`` before it
    run alone, fresh); a problem per culprit, or one for the line if none changes the run alone."""
    base = script.base
    carried = {id(p): p for p, _c, _r in script.handed if p.tick <= tick}
    candidates = sorted(carried.values(), key=lambda p: p.tick)[-tries:]
    found = []
    for p in reversed(candidates):
        fresh = execute(base.loaded, record=False, operator_script=script_for(p.at_s, p.name))
        if not base.same(fresh):
            what = f"refused ({p.decisions[0][1]})" if not p.decisions[0][0] else "accepted (no effect)"
            found.append(f"{p.where}: {what} but the run changed")
    ticks = [p.tick for p in candidates]
    return found or [f"{script.name}: the run carrying the refused/no-effect points changed at tick {tick} "
                     f"(none of ticks {ticks} changes it alone)"]


@dataclass(frozen=True)
class Unit:
    """Work for one worker: ``command`` at grid ticks ``lo`` ≤ k < ``hi`` (every ``stride``) of one mission, and
    at the run's last tick when ``last`` (the grid may step over it)."""

    mission: str
    command: str
    lo: int
    hi: int
    stride: int = STRIDE
    last: bool = False

    @property
    def ticks(self) -> list[int]:
        grid = list(range(self.lo, self.hi, self.stride))
        return grid + [self.hi - 1] if self.last and grid[-1] != self.hi - 1 else grid


def sweep_unit(unit: Unit) -> dict[str, Any]:
    """One unit's points, problems and costs (JSON-able)."""
    cpu0 = _cpu_s()
    base = baseline(unit.mission)
    problems = []
    if base.result.summary["result"] != "completed" or base.fault_kinds:
        problems.append(f"{Path(unit.mission).stem}: the baseline did not complete ({base.result.summary['reason']})")
    script, result, peak = run_line(unit.mission, unit.command, unit.ticks)
    problems += line_problems(script, result, peak)
    for p in script.points:
        problems += p.problems
    return {"mission": Path(unit.mission).stem, "command": unit.command, "lo": unit.lo, "hi": unit.hi,
            "points": [p.record() for p in script.points], "problems": problems,
            "lines": 1, "forks": script.forks, "ticks": base.ticks + script.child_ticks, "cpu_s": _cpu_s() - cpu0}


def _cpu_s() -> float:
    """CPU of this process and its reaped children [s] (the forked runs are reaped by their line)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def units(paths: Iterable[Path], commands: Iterable[str] = tuple(COMMANDS), stride: int = STRIDE,
          per_unit: int = UNIT_POINTS, ranges: list[tuple[int, int]] | None = None) -> list[Unit]:
    """The sweep's units, the costliest first (a run's remainder is what a forked point costs).

    ``ranges``: only the ticks ``lo`` ≤ k < ``hi`` of these (k a multiple of ``stride`` from ``lo``); default
    the whole run, its last tick included.
    """
    out = []
    span = per_unit * stride
    for path in paths:
        n = baseline(str(path)).ticks
        for a, b in ranges or [(0, n)]:
            out += [Unit(str(path), name, lo, min(lo + span, b, n), stride, last=ranges is None and lo + span >= n)
                    for name in commands for lo in range(a, min(b, n), span)]
    return sorted(out, key=lambda u: -(sum(baseline(u.mission).ticks - k for k in u.ticks)))


def sweep(paths: Iterable[Path], workers: int = 2, commands: Iterable[str] = tuple(COMMANDS),
          stride: int = STRIDE, ranges: list[tuple[int, int]] | None = None) -> dict[str, Any]:
    """Every command at every ``stride``-th tick of every mission (or of ``ranges``); the JSON document."""
    wall0, cpu0 = time.perf_counter(), _cpu_s()
    paths = list(paths)
    work = units(paths, commands, stride, ranges=ranges)
    if workers > 1:
        with multiprocessing.get_context("fork").Pool(workers) as pool:
            done = list(pool.imap_unordered(sweep_unit, work))
    else:
        done = [sweep_unit(u) for u in work]
    return summarize(done, paths, workers, time.perf_counter() - wall0, _cpu_s() - cpu0)


def summarize(done: list[dict[str, Any]], paths: list[Path], workers: int, wall_s: float,
              cpu_s: float) -> dict[str, Any]:
    done = sorted(done, key=lambda d: (d["mission"], d["command"], d["lo"]))
    per: dict[str, dict[str, int]] = {}
    points: dict[str, list[dict[str, Any]]] = {}
    for d in done:
        counts = per.setdefault(d["command"], {"accepted": 0, "refused": 0, "undecided": 0})
        for p in d["points"]:
            counts["accepted" if p["accepted"] else "undecided" if p["accepted"] is None else "refused"] += 1
        points.setdefault(d["mission"], []).extend(d["points"])
    problems = [x for d in done for x in (f"{d['mission']}: {p}" for p in d["problems"])]
    return {
        "missions": [p.stem for p in paths],
        "points": sum(len(v) for v in points.values()),
        "runs": {"lines": sum(d["lines"] for d in done), "forked": sum(d["forks"] for d in done),
                 "baselines": len(paths)},
        "ticks_simulated": sum(d["ticks"] for d in done),
        "cpu_s_by_mission": {m: round(sum(d["cpu_s"] for d in done if d["mission"] == m), 1) for m in points},
        "per_command": per,
        "problems": problems,
        "cpu_s": round(cpu_s, 1),
        "wall_s": round(wall_s, 1),
        "workers": workers,
        "load": [round(x, 2) for x in os.getloadavg()],
        "by_mission": points,
    }


def fresh_equivalent(path: str, name: str, tick: int) -> list[str]:
    """A forked point against a fresh ``execute`` with the same script: the same telemetry, events, decisions."""
    script, _result, _peak = run_line(path, name, [tick], keep=frozenset({tick}))
    (p,) = script.points
    base = baseline(path)
    fresh = execute(base.loaded, record=False, operator_script=script_for(p.at_s, name))
    decided = [(bool(e["accepted"]), str(e["reason"])) for e in fresh.events if e["event"] == "operator_command"]
    if p.kept is None:  # not forked: the line carried it (refused, or a note), and it must equal the fresh run
        lines, events = base.result.telemetry_lines, base.result.events
    else:
        lines, events = p.kept
    found = []
    if decided[: len(p.decisions)] != p.decisions:
        found.append(f"{p.where}: decided {p.decisions} in the sweep, {decided} in a fresh run")
    if without_run_columns(lines) != without_run_columns(fresh.telemetry_lines):
        found.append(f"{p.where}: the sweep's telemetry is not the fresh run's")
    if quiet(events) != quiet(fresh.events):
        found.append(f"{p.where}: the sweep's events are not the fresh run's")
    return found


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--missions", default="", help="comma-separated mission names (default: every example)")
    ap.add_argument("--commands", default="", help="comma-separated command names (default: all)")
    ap.add_argument("--stride", type=int, default=STRIDE)
    ap.add_argument("--points", action="store_true", help="also print every point's decision")
    args = ap.parse_args(argv)
    names = {n for n in args.missions.split(",") if n}
    paths = [p for p in MISSIONS if not names or p.stem in names]
    commands = [c for c in args.commands.split(",") if c] or list(COMMANDS)
    out = sweep(paths, workers=args.workers, commands=commands, stride=args.stride)
    if not args.points:
        out.pop("by_mission")
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 1 if out["problems"] else 0


if __name__ == "__main__":
    raise SystemExit(main())
