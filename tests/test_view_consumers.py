"""Every consumer of a run says what the run's one fold says (issue 24 item 3: RunView, engine/view.py).

Over a small corpus of recorded runs (course D with a retried tee, with a
torque-spike fault in the approach, interrupted by SIGINT in the traverse and
resumed; the inspection route with an operator's retry in the traverse; course
D with its tee 0.6 m further along than its map, whose first attempts miss the
junction): the summary.json the run wrote, the observations.json
it wrote (faults and stops, failed attempts, tees), the report's fault list
and the campaign's record (attempts and one cause per failed attempt) all
equal what ``fold(events.jsonl)`` gives. The observations and the campaign
render RunView's attempts and timeline (engine/view_records.py); a consumer
that folded events on its own (as both did before) would drift from it, and
this test is where that shows.

The view is also checked against itself: every failed attempt ended either by
its step's failure event (the same name as the attempt's end trigger) or by a
fault or stop the view lists.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from lifecycle_helpers import campaign_problems, coherence_problems
from test_balance_corpus import LIVE_ONLY, Scenario, node_times, run

from airo_mission.campaign.sweep import apply_parameter
from airo_mission.engine.session import RunResult, execute
from airo_mission.engine.view import RunView, fold
from airo_mission.engine.view_records import Exhausted, Failure, Passage
from airo_mission.mission.loader import LoadedMission, load_mission
from airo_mission.report.builder import run_context
from airo_mission.report.inputs import load_run
from airo_mission.report.record import record_job
from airo_mission.telemetry.rebuild import rebuild_summary
from airo_mission.telemetry.record import read_run_events

ROOT = Path(__file__).resolve().parent.parent
MISSIONS = ROOT / "missions"
#: course D with this seed fails attempts 1 and 2 at the tee and passes on 3 (tests/report_helpers.py)
COURSE_D_RETRIED_SEED = 5
FAILED_KINDS = ("failed attempt", "step failed")


def _corpus(tmp: Path) -> Iterator[tuple[str, LoadedMission, Path, RunResult | None]]:
    """(label, mission, run directory, the run's result; None for a resumed run: two processes' worth)."""
    for label, loaded, out, result in _runs(tmp):
        record_job(out, loaded.pipe, None)  # pipe.yaml, as ``dry-run`` writes it for the report
        yield label, loaded, out, result


def _runs(tmp: Path) -> Iterator[tuple[str, LoadedMission, Path, RunResult | None]]:
    d = load_mission(MISSIONS / "course-D.yaml")
    route = load_mission(MISSIONS / "inspection-route.yaml")
    d_times = node_times(execute(d, record=False).events)
    route_times = node_times(execute(route, record=False).events)
    out = tmp / "retried"
    yield "course-D retried tee", d, out, execute(d, seed=COURSE_D_RETRIED_SEED, out_dir=out)
    out = tmp / "fault"
    yield "course-D fault", d, out, run(d, Scenario("fault", "torque_spike", d_times["tbranch/approach"]), 0.05,
                                        out_dir=out)
    out = tmp / "resumed"
    stopped = run(d, Scenario("signal", "sigint", d_times["tbranch/traverse"]), 0.05, out_dir=out)
    assert stopped.summary["result"] == "interrupted"
    assert execute(d, resume=out).summary["result"] == "completed"
    yield "course-D interrupted and resumed", d, out, None
    out = tmp / "operator-retry"
    yield "route operator retry", route, out, run(route, Scenario("command", "retry", route_times["tbranch/traverse"]),
                                                  0.05, out_dir=out)
    # the tee 0.6 m further along than the map says: the first attempts miss it, the widened window finds it
    out = tmp / "as-built"
    late = apply_parameter(d, "as_built_offset_m", 0.6)
    yield "course-D tee 0.6 m past its map", late, out, execute(late, out_dir=out)


def _records(run_dir: Path) -> tuple[list[dict[str, Any]], dict[str, Any], list[dict[str, Any]]]:
    log, _identity = read_run_events(run_dir)
    summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    observed = json.loads((run_dir / "observations.json").read_text(encoding="utf-8"))["rows"]
    return log.events, summary, observed


def _view_failures(view: RunView) -> list[tuple[Any, ...]]:
    return [(r.step, r.attempt, round(r.t_s, 2)) for r in view.timeline if isinstance(r, Failure)]


def _summary_problems(summary: dict[str, Any], run_dir: Path, view: RunView) -> list[str]:
    rebuilt = rebuild_summary(run_dir)
    out = [f"summary.json {k}={v!r}, the fold {rebuilt.get(k)!r}" for k, v in summary.items()
           if k not in LIVE_ONLY and rebuilt.get(k) != v]
    folded = view.summary()
    out += [f"summary.json {k} != RunView's" for k in ("result", "reason", "exit_code", "steps") if folded[k] != summary[k]]
    return out


def _observation_problems(observed: list[dict[str, Any]], view: RunView) -> list[str]:
    out = []
    incidents = [("fault" if i.is_fault else "stop", i.text) for i in view.incidents]
    shown = [(r["kind"], r["detail"]) for r in observed if r["kind"] in ("fault", "stop")]
    if shown != incidents:
        out.append(f"observations' faults and stops {shown}, the fold's {incidents}")
    failed = [(r["step"], r["attempt"], round(r["t_s"], 2)) for r in observed if r["kind"] in FAILED_KINDS]
    if failed != _view_failures(view):
        out.append(f"observations' failed attempts {failed}, the fold's {_view_failures(view)}")
    tees = {r["step"]: r["attempt"] for r in observed if r["kind"] == "tee" and r["step"] is not None}
    passed = {r.step: r.attempts for r in view.timeline if isinstance(r, Passage | Exhausted)}
    if tees != passed:
        out.append(f"observations' tees {tees}, the fold's {passed}")
    for step, attempts in passed.items():
        if attempts != len(view.step_attempts(step)):
            out.append(f"tee of step {step}: {attempts} attempts, the fold has {len(view.step_attempts(step))}")
    return out


def _report_problems(run_dir: Path, observed: list[dict[str, Any]], view: RunView) -> list[str]:
    listed = [(r["kind"], r["detail"]) for r in run_context(load_run(run_dir))["faults"]]
    rows = [(r["kind"], r["detail"]) for r in observed if r["kind"] in ("fault", *FAILED_KINDS)]
    named = [i.text for i in view.faults]
    out = [] if listed == rows else [f"the report lists {listed}, observations.json {rows}"]
    if [d for k, d in listed if k == "fault"] != named:
        out.append(f"the report's faults {listed}, the fold's {named}")
    return out


def test_summary_observations_report_and_campaign_all_say_what_the_fold_says(tmp_path: Path) -> None:
    problems: list[str] = []
    seen: set[str] = set()
    for label, loaded, run_dir, result in _corpus(tmp_path):
        events, summary, observed = _records(run_dir)
        view = fold(events)
        checks = _summary_problems(summary, run_dir, view) + _observation_problems(observed, view)
        checks += _report_problems(run_dir, observed, view) + coherence_problems(view)
        if result is not None:
            assert result.events == events
            checks += campaign_problems(loaded, result, view)
        problems += [f"{label}: {p}" for p in checks]
        seen |= {a.end_trigger for a in view.attempts if a.failed}
        seen |= {"resumed"} if any(e["event"] == "resumed" for e in events) else set()
    assert problems == [], "\n".join(problems)
    # the corpus does reach what it is for: a retried tee, a fault, a resume, an operator's retry, a missed junction
    assert {"joint_overload", "fault", "resumed", "operator_retry", "missed_junction"} <= seen, seen


def test_a_consumer_that_folds_on_its_own_is_caught(tmp_path: Path) -> None:
    """The check above sees a disagreement: an observations table missing the fold's last failure fails it."""
    loaded = load_mission(MISSIONS / "course-D.yaml")
    out = tmp_path / "run"
    execute(loaded, seed=COURSE_D_RETRIED_SEED, out_dir=out)
    events, _summary, observed = _records(out)
    view = fold(events)
    assert _observation_problems(observed, view) == []
    last = max(i for i, r in enumerate(observed) if r["kind"] == "failed attempt")
    assert _observation_problems(observed[:last] + observed[last + 1:], view)


@pytest.mark.parametrize("live", [True, False])
def test_a_live_view_keeps_no_timeline_a_finished_one_every_attempt(live: bool) -> None:
    """A live view (console, terminal, MCAP state) runs for hours: it keeps the state, not the attempts."""
    loaded = load_mission(MISSIONS / "course-D.yaml")
    result = execute(loaded, seed=COURSE_D_RETRIED_SEED, record=False)
    view = RunView(live=live)
    for e in result.events:
        view.event(e)
    tee = next(s for s in result.summary["steps"] if s["kind"] == "tbranch")
    if live:
        assert view.attempts == [] and view.timeline == []
    else:
        assert len(view.step_attempts(tee["index"])) == tee["attempts"] == 3
        assert [a.succeeded for a in view.step_attempts(tee["index"])] == [False, False, True]
