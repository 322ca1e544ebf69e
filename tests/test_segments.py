"""A run in segments reads as one run (issue 29 item 2, reader side; docs/records.md "Segments").

An interrupted and resumed run is one run in two segments: every reader
(summarize, observations, the report's distance driven) must fold it to what
the uninterrupted run gives, keep its time in order, and count distance as
driven, not the jump a resume of an earlier version made (it put the
simulated robot back to its checkpoint and drove again from there).
"""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path
from typing import Any

import pytest

from airo_mission.engine.session import execute
from airo_mission.engine.signals import StopRequest
from airo_mission.errors import ConfigError
from airo_mission.mission.loader import load_mission
from airo_mission.report.builder import run_context
from airo_mission.report.inputs import load_run, write_observations
from airo_mission.telemetry.rebuild import rebuild_summary
from airo_mission.telemetry.record import read_events, read_telemetry, run_identity
from airo_mission.telemetry.rows import COLUMNS, ROW_FIELDS
from airo_mission.telemetry.segments import driven_distance_m, segment_starts

ROOT = Path(__file__).resolve().parent.parent
MISSIONS = ROOT / "missions"
PERIOD_S = 0.05


class StopAfter(StopRequest):
    """A SIGINT at the ``polls``-th poll of the stop flag (one poll a tick: tick ``polls - 1``)."""

    def __init__(self, polls: int) -> None:
        super().__init__()
        self.polls, self.at = 0, polls

    @property
    def requested(self) -> bool:
        self.polls += 1
        if self.polls >= self.at and self.signum is None:
            self.signum = 2
        return self.signum is not None


def _run(out: Path, mission: str, stop_polls: int | None = None) -> Path:
    loaded = load_mission(MISSIONS / mission)
    if stop_polls is None:
        assert execute(loaded, backend_name="sim", seed=1, out_dir=out).result == "completed"
        return out
    assert execute(loaded, backend_name="sim", seed=1, out_dir=out, stop=StopAfter(stop_polls)).result == "interrupted"
    assert execute(loaded, backend_name="sim", resume=out).result == "completed"
    return out


def _fact(ctx: dict[str, Any], name: str) -> str:
    text = json.dumps(ctx, default=str)
    start = text.index(f'["{name}", "') + len(name) + 6
    return text[start: text.index('"', start)]


def _metres(text: str) -> float:
    return float(text.removesuffix(" m"))


_SEGMENT_ONLY = {"stop", "segment end", "resume"}


def _observed(run_dir: Path) -> list[tuple[str, str, float]]:
    return [(r.kind, r.label, r.distance_m) for r in write_observations(run_dir) if r.kind not in _SEGMENT_ONLY]


def _steps(summary: dict[str, Any]) -> list[tuple[Any, ...]]:
    return [(s["kind"], s["result"], s["attempts"], len(s.get("detections") or [])) for s in summary["steps"]]


# course A: straight 0-5.1 s, tbranch approach 5.1-10.6, traverse -14.55, settle -16.55, straight -22.6
# inspection-route: inspect dwell 5.1-7.1 s, bend drive 10.25-15 (its roll is one tick, never stopped in), return 37.15-70.35;
# course D: the first attempt's back-off from 11.2 s; stopped at tick polls - 1 (0.05 s a tick)
CUTS = [
    pytest.param("course-A.yaml", 50, "step0", id="A-mid-straight"),
    pytest.param("course-A.yaml", 160, "step1_approach", id="A-approach"),
    pytest.param("course-A.yaml", 249, "step1_traverse", id="A-traverse"),
    pytest.param("course-A.yaml", 310, "step1_settle", id="A-settle"),
    pytest.param("course-A.yaml", 400, "step2", id="A-last-straight"),
    pytest.param("inspection-route.yaml", 120, "step1", id="route-inspect"),
    pytest.param("inspection-route.yaml", 250, "step3_drive", id="route-bend"),
    pytest.param("course-D.yaml", 234, "step1_backoff", id="D-retry-backoff"),
    pytest.param("inspection-route.yaml", 1000, "step8", id="route-return"),
]


@pytest.mark.parametrize(("mission", "polls", "state"), CUTS)
def test_a_two_segment_run_folds_to_the_uninterrupted_runs_summary_observations_and_distance(
    tmp_path: Path, mission: str, polls: int, state: str
) -> None:
    whole = _run(tmp_path / "whole", mission)
    two = _run(tmp_path / "two", mission, polls)
    log = read_events(two)
    (stopped,) = [e for e in log.events if e["event"] == "interrupted"]
    assert stopped["state"] == state  # stopped where the case says
    assert run_identity(log).segments == 2
    assert {e.get("run_id") for e in log.events} == {run_identity(log).run_id}  # one run, every record marked
    times = [e["t_s"] for e in log.events]
    assert times == sorted(times)

    a, b = (json.loads((p / "summary.json").read_text(encoding="utf-8")) for p in (whole, two))
    assert (b["result"], b["reason"], _steps(b)) == (a["result"], a["reason"], _steps(a))
    rebuilt = rebuild_summary(two)  # summarize folds the two segments to the summary the run wrote
    assert (rebuilt["result"], _steps(rebuilt), rebuilt.get("run_id")) == (b["result"], _steps(b), b.get("run_id"))

    rows_a, rows_b = _observed(whole), _observed(two)
    assert [r[:2] for r in rows_b] == [r[:2] for r in rows_a]
    for (_, label, da), (_, _, db) in zip(rows_a, rows_b, strict=True):
        assert db == pytest.approx(da, abs=0.02), label
    kinds = [r.kind for r in write_observations(two)]
    assert kinds.count("end") == 1 and kinds[-1] == "end" and "resume" in kinds
    obs_t = [r.t_s for r in write_observations(two)]
    assert obs_t[1:] == sorted(obs_t[1:])

    assert _metres(_fact(run_context(load_run(two)), "Distance driven")) == pytest.approx(
        _metres(_fact(run_context(load_run(whole)), "Distance driven")), abs=0.02)


# ------------------------------------------------------------------ the previous resume's jump, synthetic


def _old_resume(whole: Path, out: Path, cut_t_s: float, *, marked: bool = False) -> tuple[Path, int, int]:
    """``whole`` as the previous version's resume recorded it: stopped at ``cut_t_s``, put back to the
    checkpoint before it and driven again from there (its rows and events again, later in time).
    ``marked``: with ``run_id`` and ``segment`` on every record (format 2), else without (format 1).

    Returns the directory, the first row of the second segment and the checkpoint's row.
    """
    shutil.copytree(whole, out)
    lines = (whole / "telemetry.csv").read_text(encoding="utf-8").splitlines(keepends=True)
    lines = [",".join(x.split(",")[: len(ROW_FIELDS)]) + "\n" for x in lines]  # the values, no run columns
    header, rows = lines[0], lines[1:]
    t = [float(r.split(",", 1)[0]) for r in rows]
    events = [{k: v for k, v in json.loads(x).items() if k not in ("run_id", "segment")}
              for x in (whole / "events.jsonl").read_text(encoding="utf-8").splitlines()]
    cp = max((e for e in events if e["event"] == "checkpoint" and e["t_s"] < cut_t_s), key=lambda e: e["t_s"])
    k = next(i for i, v in enumerate(t) if v > cut_t_s)
    c = next(i for i, v in enumerate(t) if v >= cp["t_s"])
    offset = t[k - 1] + PERIOD_S - t[c]
    again = [f"{t[i] + offset:.3f}," + rows[i].split(",", 1)[1] for i in range(c, len(rows))]
    if marked:  # format 2 (today's): every row names its run and segment too
        header = header.rstrip("\n") + ",run_id,segment\n"
        rows = [r.rstrip("\n") + ",r1,0\n" for r in rows]
        again = [r.rstrip("\n") + ",r1,1\n" for r in again]
    (out / "telemetry.csv").write_text(header + "".join(rows[:k]) + "".join(again), encoding="utf-8")
    first = [e for e in events if e["t_s"] <= t[k - 1] and e["event"] != "run_ended"]
    stop = {"t_s": t[k - 1], "distance_m": first[-1]["distance_m"]}
    first += [{**stop, "event": "interrupted", "kind": "sigint", "reason": "stopped by SIGINT"},
              {**stop, "event": "transition", "from": "step1_traverse", "to": "interrupted", "trigger": "interrupt",
               "reason": "stopped by SIGINT"},
              {**stop, "event": "run_ended", "result": "interrupted", "reason": "sigint", "exit_code": 130}]
    odo_last = float(rows[k - 1].split(",")[COLUMNS.index("odometry_m")])
    resumed = {"t_s": t[c] + offset, "distance_m": cp["distance_m"], "event": "resumed", "rows": k,
               "stopped_distance_m": odo_last,
               "checkpoint": cp["seq"], "step": cp["resume_step"], "attempt": cp["resume_attempt"]}
    later = [{**e, "t_s": e["t_s"] + offset} for e in events if e["t_s"] > t[c] and e["event"] != "run_started"]
    records = [*first, resumed, *later]
    if marked:
        records = [{**e, "run_id": "r1", "segment": int(i > len(first) - 1)} for i, e in enumerate(records)]
    text = "".join(json.dumps(e) + "\n" for e in records)
    (out / "events.jsonl").write_text(text, encoding="utf-8")
    summary = {k: v for k, v in json.loads((whole / "summary.json").read_text(encoding="utf-8")).items()
               if k not in ("run_id", "segment")}  # the summary names the run its events do
    (out / "summary.json").write_text(json.dumps({**summary, **({"run_id": "r1"} if marked else {})}),
                                      encoding="utf-8")
    return out, k, c


@pytest.mark.parametrize("marked", [False, True], ids=["format-1", "format-2"])
def test_distance_driven_counts_the_drive_again_not_the_jump_back(tmp_path: Path, marked: bool) -> None:
    whole = _run(tmp_path / "whole", "course-A.yaml")
    old, k, _ = _old_resume(whole, tmp_path / "old", cut_t_s=12.45, marked=marked)
    odo = list(read_telemetry(old, columns=("odometry_m",)).columns["odometry_m"])
    times = list(read_telemetry(old, columns=("t_s",)).columns["t_s"])
    assert segment_starts(read_events(old).events, times) == [k]
    jump = abs(odo[k] - odo[k - 1])
    assert jump > 0.3  # the robot was put back from the traverse to the checkpoint at the tee's approach
    driven = sum(abs(b - a) for a, b in zip(odo[:k], odo[1:k], strict=False)) + sum(
        abs(b - a) for a, b in zip(odo[k:], odo[k + 1:], strict=False))
    assert driven_distance_m(odo, [k]) == pytest.approx(driven)
    reported = _metres(_fact(run_context(load_run(old)), "Distance driven"))
    assert reported == pytest.approx(driven, abs=0.005)
    assert not math.isclose(reported, driven + jump, abs_tol=0.1)  # the sum of |Δ| over all rows counts the jump


@pytest.mark.parametrize("marked", [False, True], ids=["format-1", "format-2"])
def test_the_previous_resumes_observations_keep_one_end_and_time_order(tmp_path: Path, marked: bool) -> None:
    whole = _run(tmp_path / "whole", "course-A.yaml")
    old, _, _ = _old_resume(whole, tmp_path / "old", cut_t_s=12.45, marked=marked)
    rows = write_observations(old)
    kinds = [r.kind for r in rows]
    assert kinds.count("end") == 1 and kinds[-1] == "end" and rows[-1].label == "run completed"
    assert "segment end" in kinds and kinds.index("segment end") < kinds.index("resume")
    assert [r.t_s for r in rows[1:]] == sorted(r.t_s for r in rows[1:])


@pytest.mark.parametrize("marked", [False, True], ids=["format-1", "format-2"])
def test_a_segment_whose_time_runs_back_is_refused_naming_line_and_times(tmp_path: Path, marked: bool) -> None:
    whole = _run(tmp_path / "whole", "course-A.yaml")
    old, _, _ = _old_resume(whole, tmp_path / "old", cut_t_s=12.45, marked=marked)
    path = old / "events.jsonl"
    events = [json.loads(x) for x in path.read_text(encoding="utf-8").splitlines()]
    i = next(i for i, e in enumerate(events) if e["event"] == "resumed")
    back = events[:i] + [{**e, "t_s": e["t_s"] - 10.0} for e in events[i:]]  # the lost-tail resume: 12.45 -> 5.2 s
    path.write_text("".join(json.dumps(e) + "\n" for e in back), encoding="utf-8")
    with pytest.raises(ConfigError, match=rf"events.jsonl:{i + 1}: time runs back to .* in segment 1 "
                                          r"\(the previous segment ended at 12.450 s\)"):
        run_identity(read_events(old))


# ------------------------------------------------------------------ summary.json of another run


def _rows_of_run(run_dir: Path, run_id: str, from_row: int = 0) -> Path:
    """``run_dir``'s telemetry with ``run_id`` in the run_id column of its rows from ``from_row`` on."""
    path = run_dir / "telemetry.csv"
    header, *rows = path.read_text(encoding="utf-8").splitlines(keepends=True)
    i = COLUMNS.index("run_id")
    for k in range(from_row, len(rows)):
        cells = rows[k].rstrip("\n").split(",")
        cells[i] = run_id
        rows[k] = ",".join(cells) + "\n"
    path.write_text(header + "".join(rows), encoding="utf-8")
    return path


def _mark(run_dir: Path, events_run: str, summary_run: str) -> None:
    _rows_of_run(run_dir, events_run)
    path = run_dir / "events.jsonl"
    events = [json.loads(x) for x in path.read_text(encoding="utf-8").splitlines()]
    path.write_text("".join(json.dumps({**e, "run_id": events_run, "segment": 0}) + "\n" for e in events),
                    encoding="utf-8")
    summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    (run_dir / "summary.json").write_text(json.dumps({**summary, "run_id": summary_run, "result": "faulted"}),
                                          encoding="utf-8")


@pytest.mark.parametrize("command", [["report", "--format", "md"], ["plot"]])
def test_another_runs_summary_beside_the_events_is_refused(tmp_path: Path, command: list[str],
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    from airo_mission.cli import main

    run_dir = _run(tmp_path / "run", "course-A.yaml")
    _mark(run_dir, "run-a", "run-b")
    assert main([command[0], str(run_dir), *command[1:]]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the record of run run-b, beside the events of run run-a" in err[0], err
    assert not (run_dir / "report.md").exists() and not (run_dir / "plot.png").exists()


def test_summarize_sets_another_runs_summary_aside_and_takes_nothing_from_it(tmp_path: Path) -> None:
    from airo_mission.cli import main

    run_dir = _run(tmp_path / "run", "course-A.yaml")
    _mark(run_dir, "run-a", "run-b")
    doc = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    doc["wall_time_s"] = 123.0
    (run_dir / "summary.json").write_text(json.dumps(doc), encoding="utf-8")
    assert main(["summarize", str(run_dir), "--json"]) == 0
    rebuilt = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    assert rebuilt["result"] == "completed" and rebuilt.get("wall_time_s") != 123.0
    assert json.loads((run_dir / "summary.previous.json").read_text(encoding="utf-8"))["run_id"] == "run-b"


def test_the_same_runs_summary_is_read(tmp_path: Path) -> None:
    run_dir = _run(tmp_path / "run", "course-A.yaml")
    _mark(run_dir, "run-a", "run-a")
    assert load_run(run_dir).summary["result"] == "faulted"  # the one written (here: edited), not rebuilt


def test_telemetry_rows_whose_time_runs_back_are_refused_by_every_reader(tmp_path: Path,
                                                                         capsys: pytest.CaptureFixture[str]) -> None:
    from airo_mission.cli import main

    run_dir = _run(tmp_path / "run", "course-A.yaml")
    path = run_dir / "telemetry.csv"
    header, *rows = path.read_text(encoding="utf-8").splitlines(keepends=True)
    path.write_text(header + "".join(rows) + "".join(rows[:5]), encoding="utf-8")  # another segment's rows at 0 s
    robot = str(tmp_path / "robot.yaml")
    for command in (["report", "--format", "md"], ["plot"], ["summarize"], ["calibrate", "-o", robot], ["compare"]):
        assert main([command[0], str(run_dir), *command[1:]]) == 2, command
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"telemetry.csv:{len(rows) + 2}: t_s runs back from" in err[-1], (command, err)


def test_resume_reads_the_events_under_the_one_policy(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--resume skipped a damaged middle line of events.jsonl; the readers refuse it, so the resume does too."""
    from airo_mission.cli import main

    loaded = load_mission(MISSIONS / "course-A.yaml")
    out = tmp_path / "run"
    assert execute(loaded, backend_name="sim", seed=1, out_dir=out, stop=StopAfter(160)).result == "interrupted"
    path = out / "events.jsonl"
    lines = path.read_text(encoding="utf-8").splitlines(keepends=True)
    path.write_text("".join(lines[:3]) + "{not json\n" + "".join(lines[3:]), encoding="utf-8")
    before = path.read_bytes()
    assert main(["run", str(MISSIONS / "course-A.yaml"), "--resume", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "events.jsonl:4: not an event" in err[0], err
    assert path.read_bytes() == before  # nothing appended
    with pytest.raises(ConfigError, match=r"events.jsonl:4: not an event"):  # the engine's own resume too
        execute(loaded, backend_name="sim", resume=out)
    assert path.read_bytes() == before


def test_a_lost_telemetry_tail_is_driven_distance_not_a_jump(tmp_path: Path) -> None:
    """Stopped at 15.55 s with the telemetry after ~5 s lost: the resumed run drove those metres too."""
    loaded = load_mission(MISSIONS / "course-A.yaml")
    whole = _run(tmp_path / "whole", "course-A.yaml")
    out = tmp_path / "tail"
    assert execute(loaded, backend_name="sim", seed=1, out_dir=out, stop=StopAfter(312)).result == "interrupted"
    path = out / "telemetry.csv"
    path.write_text("".join(path.read_text(encoding="utf-8").splitlines(keepends=True)[:104]), encoding="utf-8")
    assert execute(loaded, backend_name="sim", resume=out).result == "completed"
    odo = list(read_telemetry(out, columns=("odometry_m",)).columns["odometry_m"])
    (start,) = segment_starts(read_events(out).events, list(read_telemetry(out, columns=("t_s",)).columns["t_s"]))
    assert odo[start] - odo[start - 1] > 0.3  # the lost tail: the robot was farther on than the last row
    reported = _metres(_fact(run_context(load_run(out)), "Distance driven"))
    assert reported == pytest.approx(_metres(_fact(run_context(load_run(whole)), "Distance driven")), abs=0.02)
