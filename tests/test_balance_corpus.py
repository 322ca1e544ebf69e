"""The balance invariant over a corpus of runs (issue 24, "Checked by").

Every example mission (``missions/*.yaml``) × {no fault; each simulator fault
kind at the middle of each kind of node the mission has (a straight, a bend's
roll and drive, an inspection, a return, each T-branch phase: approach,
traverse, settle, back-off); SIGINT and SIGTERM there (the stop request their
handlers set, asked at that tick: tests/test_signals.py sends real signals);
the operator's brake, abort, skip, retry and a hold resumed 2 s later there}.
In every run:

* every started step, attempt and phase has exactly one end, with a reason
  (and the trigger that ended it), nothing ends that did not start, event
  times never run back, ``run_ended`` comes once and last
  (``tests/lifecycle_helpers.py``); every ``hold_started`` has its
  ``hold_ended`` before ``run_ended`` (a hold the run's end finds is ended
  then: a mission timeout during a hold left it open);
* the summary the run wrote equals the fold of its events (``RunView``,
  engine/view.py) in every field a fold can know;
* the console, the observations table and the fold name the same faults and
  stops, in the same words;
* the campaign's record has the fold's attempts and one cause per failed
  attempt, the observations' failed attempts are the fold's failures, and
  every failed attempt ended by its own failure event or a fault or stop
  (RunView's attempts, engine/view_records.py).

Why a corpus: on main 9709898 a fault, a signal, the brake or a hold timeout
set the state around the machine, so the leaving step, attempt and phase were
never ended (course D with a torque spike at 6 s: 2 ``attempt_started``, 1
``attempt_ended``). One run per cell is deterministic (seeded simulator,
scripted commands, a stop request that asks at a given tick).

Cost: the ~700 runs of the in-memory sweep are dry-runs without a run
directory (most end early: a fault or a stop ends the run); the recorded part
(summary.json == fold of events.jsonl == ``airo-mission summarize``,
observations.json's faults and stops == the fold's, a hold nobody resumes
ending in its timeout; the report's faults == the fold's on one mission, its
plots being slow) runs a dozen scenarios on three missions only: the
recorder's files are the same code for every mission. About 20 s of CPU
(40 s on two loaded cores).
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import io
import json
import math
import threading
import typing
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
from lifecycle_helpers import balance_problems, campaign_problems, coherence_problems

from airo_mission.cli import main
from airo_mission.engine.operator import parse_command
from airo_mission.engine.operator_script import OperatorScript, ScriptEntry
from airo_mission.engine.session import RunResult, execute
from airo_mission.engine.signals import StopRequest
from airo_mission.engine.view import fold
from airo_mission.engine.view_records import Failure
from airo_mission.mission.backend_options import FaultInjection
from airo_mission.mission.loader import LoadedMission, load_mission
from airo_mission.operator.console.fold import ConsoleFold
from airo_mission.report.builder import run_context
from airo_mission.report.inputs import load_run
from airo_mission.telemetry.observations import observation_rows
from airo_mission.telemetry.rebuild import rebuild_summary
from airo_mission.telemetry.rows import COLUMNS

ROOT = Path(__file__).resolve().parent.parent
MISSIONS = sorted((ROOT / "missions").glob("*.yaml"))
FAULT_KINDS: tuple[str, ...] = typing.get_args(FaultInjection.model_fields["kind"].annotation)
#: a fault short enough that some runs ride it out (a 0.3 s torque spike faults; a 0.3 s freeze may not)
FAULT_S = 0.3
SIGNALS = {"sigint": 2, "sigterm": 15}
COMMANDS = ("brake", "abort", "skip", "retry", "hold-resume", "hold-timeout")
#: only the live process knows these (the fold carries them over or says None)
LIVE_ONLY = {"wall_time_s", "backend", "overruns", "rebuilt", "rebuilt_after_crash", "dropped_lines",
             "mission_copy_matches", "observations_error"}
I_T, I_ODO = COLUMNS.index("t_s"), COLUMNS.index("odometry_m")
#: ends of an attempt that are a fault or a stop of the run (the fold's incidents), not a step's failure event


@dataclasses.dataclass(frozen=True)
class Scenario:
    """One cell of the corpus: ``what`` (a fault kind, a signal, a command or ``none``) at ``at_s``."""

    family: str  # none | fault | signal | command
    what: str
    at_s: float = 0.0
    where: str = ""

    @property
    def label(self) -> str:
        return self.family if self.family == "none" else f"{self.what}@{self.where}({self.at_s:.2f} s)"


class _StopAtTick(StopRequest):
    """A stop request that asks at the tick loop's ``n``-th poll (once per tick), as a signal would.

    Only the loop's thread counts: the watchdog beside it polls too (engine/watchdog.py).
    """

    def __init__(self, n: int, signum: int) -> None:
        super().__init__()
        self._n, self._sig = n, signum
        self._loop = threading.current_thread()

    @property
    def requested(self) -> bool:
        if threading.current_thread() is self._loop:
            self._n -= 1
            if self._n <= 0 and self.signum is None:
                self.signum = self._sig
        return self.signum is not None


@functools.cache
def _baseline(path: Path) -> tuple[LoadedMission, RunResult]:
    loaded = load_mission(path)
    return loaded, execute(loaded, record=False)


def _period_s(result: RunResult) -> float:
    """The tick period of a run, from its first two telemetry rows."""
    first, second = (float(line.split(",")[I_T]) for line in result.telemetry_lines[1:3])
    return second - first


def node_times(events: list[dict[str, Any]]) -> dict[str, float]:
    """The middle of the first node of each kind: ``straight``, ``tbranch/approach``, ``bend/roll``, ..."""
    kinds = {e["step"]: e.get("kind") for e in events if e["event"] == "step_entered"}
    entered: dict[tuple[Any, ...], float] = {}
    phased: set[int] = set()
    times: dict[str, float] = {}
    for e in events:
        name = e["event"]
        if name == "step_entered":
            entered[(e["step"],)] = e["t_s"]
        elif name == "phase_entered":
            entered[(e["step"], e["phase"])] = e["t_s"]
            phased.add(e["step"])
        elif name == "phase_ended" and (e["step"], e["phase"]) in entered:
            t0 = entered[(e["step"], e["phase"])]
            times.setdefault(f"{kinds.get(e['step'])}/{e['phase']}", (t0 + e["t_s"]) / 2)
        elif name == "step_ended" and (e["step"],) in entered and e["step"] not in phased:
            times.setdefault(str(kinds.get(e["step"])), (entered[(e["step"],)] + e["t_s"]) / 2)
    return times


def scenarios(events: list[dict[str, Any]]) -> Iterator[Scenario]:
    yield Scenario("none", "none")
    for where, t in node_times(events).items():
        for kind in FAULT_KINDS:
            yield Scenario("fault", kind, t, where)
        for sig in SIGNALS:
            yield Scenario("signal", sig, t, where)
        for command in COMMANDS:
            yield Scenario("command", command, t, where)


def _script(entries: list[tuple[float, str]]) -> OperatorScript:
    return OperatorScript([(ScriptEntry(at_s=t, command=name), parse_command(name, {}, "script"))
                           for t, name in entries])


def _with_fault(loaded: LoadedMission, kind: str, at_s: float) -> LoadedMission:
    options = loaded.mission.backend.options
    faults = [*options.faults, FaultInjection(kind=kind, at_s=at_s, duration_s=FAULT_S)]  # type: ignore[arg-type]
    backend = loaded.mission.backend.with_options(options.model_copy(update={"faults": faults}))
    return dataclasses.replace(loaded, mission=loaded.mission.model_copy(update={"backend": backend}))


def _max_hold(loaded: LoadedMission, max_hold_s: float) -> LoadedMission:
    policy = loaded.mission.operator.model_copy(update={"max_hold_s": max_hold_s})
    return dataclasses.replace(loaded, mission=loaded.mission.model_copy(update={"operator": policy}))


def run(loaded: LoadedMission, s: Scenario, period_s: float, **kw: Any) -> RunResult:
    """The scenario's run (a stop asks at the tick of ``at_s``): in memory unless ``out_dir`` is given."""
    kw.setdefault("record", "out_dir" in kw)
    if s.family == "fault":
        return execute(_with_fault(loaded, s.what, s.at_s), **kw)
    if s.family == "signal":
        return execute(loaded, stop=_StopAtTick(max(1, round(s.at_s / period_s)), SIGNALS[s.what]), **kw)
    if s.family == "command":
        if s.what == "hold-timeout":  # nobody resumes: operator.max_hold_s 5 s ends the run
            return execute(_max_hold(loaded, 5.0), operator_script=_script([(s.at_s, "hold")]), **kw)
        entries = [(s.at_s, "hold"), (s.at_s + 2.0, "resume")] if s.what == "hold-resume" else [(s.at_s, s.what)]
        return execute(loaded, operator_script=_script(entries), **kw)
    return execute(loaded, **kw)


def _holds_balanced(events: list[dict[str, Any]]) -> list[str]:
    """Every ``hold_started`` has one ``hold_ended`` before ``run_ended`` (a hold the run's end finds is ended)."""
    held: float | None = None
    problems = []
    for e in events:
        if e["event"] == "hold_started":
            if held is not None:
                problems.append(f"hold_started at {e['t_s']} s inside the hold of {held} s")
            held = e["t_s"]
        elif e["event"] == "hold_ended":
            if held is None:
                problems.append(f"hold_ended at {e['t_s']} s without a hold")
            held = None
    if held is not None:
        problems.append(f"the hold of {held} s never ended")
    return problems


def _last_row(result: RunResult) -> SimpleNamespace | None:
    if len(result.telemetry_lines) < 2:
        return None
    cells = result.telemetry_lines[-1].rstrip("\n").split(",")
    return SimpleNamespace(t_s=float(cells[I_T]), odometry_m=float(cells[I_ODO]))


def _same(live: dict[str, Any], other: dict[str, Any], what: str) -> list[str]:
    return [f"{key}: summary {value!r} != {what} {other.get(key)!r}"
            for key, value in live.items() if key not in LIVE_ONLY and other.get(key) != value]


def _named_faults(loaded: LoadedMission, events: list[dict[str, Any]]) -> tuple[list[str], list[str], list[str]]:
    """The faults and stops, in words: the fold's, the console's and the observations'."""
    view = fold(events)
    console = ConsoleFold(loaded.mission.name, list(view.kinds))
    for e in events:
        console.event(e)
    shown = console.doc({}, read_only=True, live=False)["faults"]
    rows = [r.detail for r in observation_rows(loaded, events) if r.kind in ("fault", "stop")]
    return [i.text for i in view.incidents], list(shown), rows


def _attempt_problems(loaded: LoadedMission, result: RunResult) -> list[str]:
    """The campaign's record and the observations' failed attempts against the fold's attempts (RunView)."""
    view = fold(result.events)
    out = campaign_problems(loaded, result, view) + coherence_problems(view)
    rows = [(r.step, r.attempt) for r in observation_rows(loaded, result.events)
            if r.kind in ("failed attempt", "step failed")]
    fails = [(f.step, f.attempt) for f in view.timeline if isinstance(f, Failure)]
    if rows != fails:
        out.append(f"observations' failed attempts {rows}, the fold's {fails}")
    return out


def problems_of(loaded: LoadedMission, result: RunResult) -> list[str]:
    """What breaks the invariant in one run (empty: it holds); the summary checked here for an in-memory run."""
    events = result.events
    problems = balance_problems(events) + _holds_balanced(events)
    if result.run_dir is None:  # a recorded run's rows are in telemetry.csv: checked by its rebuild
        view = fold(events, _last_row(result), rows=max(0, len(result.telemetry_lines) - 1))
        problems += _same(result.summary, view.summary(), "fold")
    folded, console, rows = _named_faults(loaded, events)
    if not (folded == console == rows):
        problems.append(f"faults named differently: fold {folded}, console {console}, observations {rows}")
    problems += _attempt_problems(loaded, result)
    if any(math.isnan(e["t_s"]) for e in events if isinstance(e.get("t_s"), float)):
        problems.append("an event without a time")
    return problems


@pytest.mark.parametrize("path", MISSIONS, ids=[p.stem for p in MISSIONS])
def test_every_start_has_one_end_in_every_run_of_the_corpus(path: Path) -> None:
    loaded, base = _baseline(path)
    period = _period_s(base)
    assert base.summary["result"] == "completed", base.summary["reason"]
    failures: list[str] = []
    ends: set[str] = set()
    for s in scenarios(base.events):
        result = base if s.family == "none" else run(loaded, s, period)
        ends.add(result.summary["result"])
        failures += [f"{s.label}: {p}" for p in problems_of(loaded, result)]
    assert failures == [], "\n".join(failures[:40])
    assert {"completed", "faulted", "interrupted"} <= ends  # the corpus does reach the abnormal ends


RECORDED = ("course-D", "course-H", "inspection-route")


def _recorded_scenarios(events: list[dict[str, Any]]) -> Iterator[Scenario]:
    times = node_times(events)
    yield Scenario("none", "none")
    yield Scenario("fault", "torque_spike", times["tbranch/approach"], "tbranch/approach")
    yield Scenario("fault", "comm_loss", times["tbranch/traverse"], "tbranch/traverse")
    for sig in SIGNALS:
        yield Scenario("signal", sig, times["tbranch/approach"], "tbranch/approach")
    for command in COMMANDS:
        yield Scenario("command", command, times["tbranch/traverse"], "tbranch/traverse")
    yield Scenario("command", "hold-timeout", times["tbranch/approach"], "tbranch/approach")  # a hold accepted


def _summarize_json(run_dir: Path) -> dict[str, Any]:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["summarize", str(run_dir), "--json"]) == 0
    return json.loads(out.getvalue())


@pytest.mark.parametrize("name", RECORDED)
def test_the_summary_is_the_fold_of_the_records_and_what_summarize_rebuilds(tmp_path: Path, name: str) -> None:
    loaded, base = _baseline(ROOT / "missions" / f"{name}.yaml")
    failures: list[str] = []
    timeouts = 0
    for i, s in enumerate(_recorded_scenarios(base.events)):
        out = tmp_path / f"run{i}"
        result = run(loaded, s, _period_s(base), out_dir=out)
        written = json.loads((out / "summary.json").read_text(encoding="utf-8"))
        recorded = [json.loads(line) for line in (out / "events.jsonl").read_text(encoding="utf-8").splitlines()]
        observed = json.loads((out / "observations.json").read_text(encoding="utf-8"))
        checks = problems_of(loaded, result) + balance_problems(recorded)
        held = any(e["event"] == "hold_started" for e in recorded)
        if s.what == "hold-timeout" and held and not written["reason"].startswith("hold_timeout"):
            checks.append(f"a hold nobody resumed ended as {written['reason']!r}")
        checks += _same(result.summary, written, "summary.json")
        checks += [] if recorded == json.loads(json.dumps(result.events)) else ["events.jsonl != the run's events"]
        checks += _same(written, rebuild_summary(out), "fold of events.jsonl")
        checks += _same(written, _summarize_json(out), "airo-mission summarize")
        faults = [r["detail"] for r in observed["rows"] if r["kind"] in ("fault", "stop")]
        folded, _console, _rows = _named_faults(loaded, recorded)
        checks += [] if faults == folded else [f"observations.json names {faults}, the fold {folded}"]
        if s.family == "fault" and name == RECORDED[0]:  # the report (its plots are slow: one mission)
            in_report = [r["detail"] for r in run_context(load_run(out))["faults"] if r["kind"] == "fault"]
            named = [i.text for i in fold(recorded).faults]
            checks += [] if in_report == named and named else [f"the report names {in_report}, the fold {named}"]
        failures += [f"{s.label}: {p}" for p in checks]
        timeouts += held and s.what == "hold-timeout"
    assert failures == [], "\n".join(failures[:40])
    assert timeouts, "no hold was accepted to time out"
