"""Operator commands are safe wherever they are accepted (issue 24, "Checked by"; pre-emption: engine/preemption.py).

Every command of ``COMMANDS`` (bench/sweep_operator.py) is sent, as an operator script (so
every run is deterministic), at every 5th tick of every example mission, and each run is
compared with the same mission's run without it:

* it never has a fault the run without the command has not (over-torque in the T-branch
  traverse: on main 9709898 ``retry`` 1.15 s after the trigger backed the head out of the side
  opening, 5.36 Nm against 3.76 Nm on course D, and ``abort`` with ``on_abort: return`` 13.88
  Nm on the inspection route);
* the measured joint torque ``tau3_nm`` never exceeds the mission's
  ``safety.max_joint_torque_nm``, in any row;
* a refused command (every command of the entry refused) leaves the run as it was: the same
  telemetry, byte for byte, and the same events but the decision itself;
* every command is decided (accepted or refused, recorded), the last tick's included.

The commands: ``brake``, ``abort``, ``skip``, ``retry``, ``switch``, ``hold`` (resumed 1 s later:
a hold nobody resumes waits for ``operator.max_hold_s``), a hold with a 5 cm ``jog`` back in it
(resumed 3 s later), and alone ``resume``, ``jog`` and ``note`` (refused but for ``note``: they
act only while held). The missions include a pass-straight tee (gas-main: ``switch`` refused in
all of it, saying why) and one with ``on_abort: return`` (the inspection route).

How the ~57 000 points are affordable (bench/sweep_operator.py's docstring): refused points
(and notes) are carried together by one run per (mission, command, range of ticks) that must
equal the baseline; an accepted point is a fork of that run at its tick, which then runs alone to
its end. ``test_a_forked_point_is_a_fresh_run`` checks the shortcut against fresh runs, and the
two mutation tests that the sweep finds the hazards it is for.

Every mission is swept here at every 5th tick but the largest, long-main (17 000 ticks a run:
its hold and hold-jog points alone are ~6 800 forked remainders of ~8 500 ticks, most of the
full sweep's 607 s of CPU, 750 s wall on two cores at load 5-6); long-main gets every 5th tick of
its first tee (a branch exit) and every 250th tick elsewhere, for every command. ``python
bench/sweep_operator.py`` runs all of it, long-main at every 5th tick included (figures in
docs/engine.md, "Pre-emption").
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

import pytest
from bench_helpers import load_bench

from airo_mission.engine.operating import OperatorDesk
from airo_mission.engine.preemption import NOW
from airo_mission.engine.steps import tbranch

sweeper = load_bench("sweep_operator")

ROOT = Path(__file__).resolve().parent.parent
MISSIONS = sorted((ROOT / "missions").glob("*.yaml"))
#: swept here on a coarser grid (see the docstring; None: every mission in full), the bench script sweeps it fully
LARGEST: str | None = "long-main"
WORKERS = min(2, os.cpu_count() or 1)


def _tbranch_ticks(base: Any, first_only: bool = False) -> list[range]:
    """The tick ranges of the mission's tbranch steps (the first only, or all)."""
    rows = base.result.telemetry_lines[1:]
    t_of = {float(line.split(",", 1)[0]): k for k, line in enumerate(rows)}
    bounds = [t_of[e["t_s"]] for e in base.result.events
              if e["event"] in ("step_entered", "step_ended") and e.get("kind") == "tbranch"]
    spans = [range(a, b + 1) for a, b in zip(bounds[::2], bounds[1::2], strict=True)]
    return spans[:1] if first_only else spans


@functools.cache
def _swept(stem: str) -> dict[str, Any]:
    """The sweep of one mission: every 5th tick (long-main: its first tee, and every 50th grid tick)."""
    path = ROOT / "missions" / f"{stem}.yaml"
    if stem != LARGEST:
        return sweeper.sweep([path], workers=WORKERS)
    base = sweeper.baseline(str(path))
    (tee,) = _tbranch_ticks(base, first_only=True)
    start = tee.start - tee.start % sweeper.STRIDE
    out = sweeper.sweep([path], workers=WORKERS, ranges=[(start, tee.stop)])
    coarse = sweeper.sweep([path], workers=WORKERS, stride=50 * sweeper.STRIDE)
    out["problems"] += coarse["problems"]
    out["by_mission"][stem] += coarse["by_mission"][stem]
    return out


def _decisions(stem: str) -> dict[tuple[int, str], dict[str, Any]]:
    return {(p["tick"], p["command"]): p for p in _swept(stem)["by_mission"][stem]}


@pytest.mark.parametrize("path", MISSIONS, ids=[p.stem for p in MISSIONS])
def test_a_command_anywhere_never_faults_never_over_torques_and_a_refused_one_changes_nothing(path: Path) -> None:
    out = _swept(path.stem)
    assert out["problems"] == [], "\n".join(out["problems"][:40])
    decisions = _decisions(path.stem)
    n = sweeper.baseline(str(path)).ticks
    if path.stem != LARGEST:  # every 5th tick and the last one, for every command
        grid = set(range(0, n, sweeper.STRIDE)) | {n - 1}
        assert {k for k, _name in decisions} == grid
        assert len(decisions) == len(grid) * len(sweeper.COMMANDS)
    assert all(d["accepted"] is not None for d in decisions.values())
    accepted = {name for (_tick, name), d in decisions.items() if d["accepted"]}
    expected = {"brake", "abort", "hold", "hold-jog", "note"}
    if path.stem in ("course-D", "inspection-route", "gas-main", "long-main"):
        expected.add("retry")
    assert expected - accepted == set(), f"never accepted: {sorted(expected - accepted)}"
    if path.stem in ("course-D", "inspection-route"):  # a turn: switch is taken in its approach
        assert "switch" in accepted
    if path.stem == "gas-main":  # the first tee is passed straight: switch refused in all of it (its approach: why)
        (tee,) = _tbranch_ticks(sweeper.baseline(str(path)), first_only=True)
        switches = [d for (tick, name), d in decisions.items() if name == "switch" and tick in tee]
        assert switches and not any(d["accepted"] for d in switches)
        assert any("passed straight" in d["reason"] for d in switches)


def _samples(stem: str) -> list[tuple[int, str]]:
    """Per command, its first accepted and first refused point, and the last tick's."""
    decisions = _decisions(stem)
    picked: dict[tuple[str, bool], int] = {}
    for (tick, name), d in sorted(decisions.items()):
        picked.setdefault((name, bool(d["accepted"])), tick)
    last = max(tick for tick, _name in decisions)
    return sorted({(tick, name) for (name, _a), tick in picked.items()} | {(last, "hold"), (last, "brake")})


@pytest.mark.parametrize("stem", ["course-D", "inspection-route", "gas-main", "course-H"])
def test_a_forked_point_is_a_fresh_run(stem: str) -> None:
    """The sweep's shortcut (a fork of the line at the tick; a refused point carried by the line) gives what a
    fresh run with that command alone gives: the same decisions, telemetry and events."""
    path = str(ROOT / "missions" / f"{stem}.yaml")
    found = [x for tick, name in _samples(stem) for x in sweeper.fresh_equivalent(path, name, tick)]
    assert found == []


def test_the_sweep_finds_a_retry_taken_at_once_in_the_traverse(monkeypatch: pytest.MonkeyPatch) -> None:
    """The bug of main 9709898: a retry that backs out of the side opening at once over-torques the joint."""
    monkeypatch.setitem(tbranch.PREEMPT["traverse"], "retry", NOW)
    out = sweeper.sweep([ROOT / "missions" / "course-D.yaml"], workers=1, commands=["retry"], ranges=[(200, 260)])
    assert any(p.startswith("course-D: retry at tick 230 (11.50 s): new fault") and "over_torque" in p
               for p in out["problems"]), out["problems"]


def test_the_sweep_finds_a_refused_command_that_changes_the_run(monkeypatch: pytest.MonkeyPatch) -> None:
    """A refusal with a side effect (here: one refused jog still holds the robot) is reported."""
    decide = OperatorDesk.decide

    def leaky(self: OperatorDesk, command: Any, future: Any, frame: Any) -> None:
        decide(self, command, future, frame)
        if command.name == "jog" and not self.state.held and self.state.tick == 100:
            self._start_hold("a refused jog that acted")
    monkeypatch.setattr(OperatorDesk, "decide", leaky)
    out = sweeper.sweep([ROOT / "missions" / "course-D.yaml"], workers=1, commands=["jog"], ranges=[(90, 110)])
    assert "course-D: jog at tick 100 (5.00 s): refused (jog only while held (hold first)) but the run changed" in out["problems"]
