"""Operator commands are safe wherever they are accepted (issue 24, "Checked by"; pre-emption: engine/preemption.py).

Each command is sent (an operator script, so every run is deterministic) at
a grid of ticks of every example mission, and each run is compared with the
same mission's run without it:

* it never has a fault the run without the command has not (over-torque in
  the T-branch traverse: on main 9709898 ``retry`` 1.15 s after the trigger
  backed the head out of the side opening, 5.36 Nm against 3.76 Nm on course
  D, and ``abort`` with ``on_abort: return`` 13.88 Nm on the inspection route);
* the measured joint torque ``tau3_nm`` never exceeds the mission's
  ``safety.max_joint_torque_nm``, in any row;
* a refused command (every command of the entry refused) leaves the run as
  it was: the same telemetry, byte for byte, and the same events but the
  decision itself;
* every command is decided (accepted or refused, recorded), the last tick's
  included.

The commands: ``brake``, ``abort``, ``skip``, ``retry``, ``switch``, ``hold``
(resumed 1 s later: a hold nobody resumes waits for ``operator.max_hold_s``),
a hold with a 5 cm ``jog`` back in it (resumed 3 s later), and alone
``resume``, ``jog`` and ``note`` (refused but for ``note``: they act only
while held).

The grid (a full sweep, every 5th tick of every mission for every command,
is ~40 000 runs, too slow for CI on two cores): every 5th tick of the
T-branch steps of course D (a branch exit, the over-torque case) and the
inspection route (``on_abort: return``, a bend and inspections), and of the
first tee of the gas main (passed straight: ``switch`` refused in all of
it) and course H's back-offs (its first attempts fail), for the commands
that move the robot; and for every command, 3 to 24
ticks spread evenly over the whole of every example mission (about 60 000
simulated ticks each; long-main, 17 000 ticks a run, gets 3). The fine grid
is what finds a hazard: with ``retry`` and ``abort`` taking effect at once
in the traverse, one tick of course D's (15.35 s) reaches 13.8 Nm, which a
coarse grid steps over. About 70 s of CPU.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Any

import pytest

from airo_mission.engine.operator import parse_command
from airo_mission.engine.operator_script import OperatorScript, ScriptEntry
from airo_mission.engine.session import RunResult, execute
from airo_mission.engine.view import fold
from airo_mission.mission.loader import LoadedMission, load_mission
from airo_mission.telemetry.rows import COLUMNS, without_run_columns

ROOT = Path(__file__).resolve().parent.parent
MISSIONS = sorted((ROOT / "missions").glob("*.yaml"))
#: the missions whose T-branch steps are swept at every 5th tick: how many of their tees (None: all), or one
#: phase (course H's back-offs: its first attempts fail)
FINE: dict[str, int | str | None] = {"course-D": None, "inspection-route": None, "gas-main": 1,
                                     "course-H": "backoff"}
FINE_STRIDE = 5
#: the coarse grid: about this many simulated ticks per mission (every command at each point), 3 to 24 points
COARSE_TICKS = 60_000
I_T, I_TAU3 = COLUMNS.index("t_s"), COLUMNS.index("tau3_nm")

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
#: the commands also swept on the fine grid (the others only act while held, never move the robot, or, ``skip``,
#: are refused in a tee: ``operator.allow_skip`` is ``[inspect]`` in every example)
MOVING = ("brake", "abort", "retry", "switch", "hold", "hold-jog")
#: fields that differ between two runs of the same thing (the wall clock, the run's random id)
PER_RUN = ("started_utc", "ended_utc", "run_id")


@functools.cache
def _baseline(path: Path) -> tuple[LoadedMission, RunResult]:
    loaded = load_mission(path)
    return loaded, execute(loaded, record=False)


def _rows(result: RunResult) -> list[list[str]]:
    return [line.split(",") for line in result.telemetry_lines[1:]]


def _script(at_s: float, entries: list[tuple[float, str, dict[str, Any]]]) -> OperatorScript:
    return OperatorScript([(ScriptEntry(at_s=at_s + dt, command=name, args=args), parse_command(name, args, "script"))
                           for dt, name, args in entries])


def grid(events: list[dict[str, Any]], rows: list[list[str]], fine: bool, tees: int | str | None = None,
         ) -> list[tuple[int, str]]:
    """(tick, command name) pairs: the coarse grid's ticks for every command; every 5th tick of a tee for MOVING.

    ``tees``: how many of the mission's tees the fine grid covers (None: all), or one phase's name (its every
    occurrence).
    """
    n = len(rows)
    points = min(24, max(3, COARSE_TICKS // (n * len(COMMANDS))))
    coarse = sorted({round(i * (n - 1) / (points - 1)) for i in range(points)})
    pairs = [(k, name) for k in coarse for name in COMMANDS]
    if fine:
        t_of = {float(r[I_T]): k for k, r in enumerate(rows)}
        by_phase = isinstance(tees, str)
        opens, closes = ("phase_entered", "phase_ended") if by_phase else ("step_entered", "step_ended")
        spans = []
        for e in events:
            if e["event"] not in (opens, closes) or (e.get("phase") != tees if by_phase else e["kind"] != "tbranch"):
                continue
            if e["event"] == opens:
                start = t_of[e["t_s"]]
            else:
                spans.append(range(start, t_of[e["t_s"]] + 1, FINE_STRIDE))
        chosen = spans[: tees if isinstance(tees, int) else None]
        pairs += [(k, name) for span in chosen for k in span if k not in coarse for name in MOVING]
    return pairs


def _quiet(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The events but the operator's decisions, without the fields that differ from run to run."""
    return [{k: v for k, v in e.items() if k not in PER_RUN} for e in events if e["event"] != "operator_command"]


def problems(loaded: LoadedMission, base: RunResult, tick: int, name: str) -> tuple[list[str], dict[str, Any]]:
    """What goes wrong when ``name`` is sent at ``tick`` of the mission's run (empty: nothing); its first decision."""
    rows = _rows(base)
    at_s = float(rows[tick][I_T]) - float(rows[0][I_T])  # run time: seconds since the first frame
    result = execute(loaded, record=False, operator_script=_script(at_s, COMMANDS[name]))
    where = f"{name} at tick {tick} ({at_s:.2f} s)"
    found = []
    before = {i.kind for i in fold(base.events).faults}
    new = sorted({i.text for i in fold(result.events).faults if i.kind not in before})
    if new:
        found.append(f"{where}: new fault {new} ({result.summary['reason']})")
    limit = loaded.mission.safety.max_joint_torque_nm
    peak = max((abs(float(r[I_TAU3])) for r in _rows(result)), default=0.0)
    if peak > limit:
        found.append(f"{where}: joint torque {peak:.2f} Nm over the {limit} Nm limit")
    decided = [e for e in result.events if e["event"] == "operator_command"]
    if len(decided) < len([d for d in COMMANDS[name] if d[0] == 0.0]):
        return [*found, f"{where}: never decided"], {}
    if not any(e["accepted"] for e in decided):
        same = (without_run_columns(result.telemetry_lines) == without_run_columns(base.telemetry_lines)
                and _quiet(result.events) == _quiet(base.events))
        if not same:
            found.append(f"{where}: refused ({decided[0]['reason']}) but the run changed")
    return found, decided[0]


@pytest.mark.parametrize("path", MISSIONS, ids=[p.stem for p in MISSIONS])
def test_a_command_anywhere_never_faults_never_over_torques_and_a_refused_one_changes_nothing(path: Path) -> None:
    loaded, base = _baseline(path)
    assert base.summary["result"] == "completed", base.summary["reason"]
    found: list[str] = []
    decisions: dict[tuple[int, str], dict[str, Any]] = {}
    pairs = grid(base.events, _rows(base), path.stem in FINE, FINE.get(path.stem))
    for tick, name in pairs:
        wrong, decisions[tick, name] = problems(loaded, base, tick, name)
        found += wrong
    assert found == [], "\n".join(found[:40])
    accepted = {name for (_tick, name), d in decisions.items() if d.get("accepted")}
    expected = {"brake", "abort", "hold", "hold-jog", "note"} | ({"retry"} if path.stem in ("course-D", "inspection-route", "gas-main") else set())
    assert expected - accepted == set(), f"never accepted: {sorted(expected - accepted)}"
    if path.stem in ("course-D", "inspection-route"):  # a turn: switch is taken in its approach
        assert "switch" in accepted
    if path.stem == "gas-main":  # the first tee is passed straight: switch refused in all of it (its approach: why)
        switches = [d for (tick, name), d in decisions.items() if name == "switch" and tick in _first_tee(base)]
        assert switches and not any(d["accepted"] for d in switches)
        assert any("passed straight" in d["reason"] for d in switches)


def _first_tee(base: RunResult) -> range:
    """The ticks of the mission's first tbranch step."""
    t_of = {float(r[I_T]): k for k, r in enumerate(_rows(base))}
    bounds = [t_of[e["t_s"]] for e in base.events
              if e["event"] in ("step_entered", "step_ended") and e.get("kind") == "tbranch"]
    return range(bounds[0], bounds[1] + 1)
