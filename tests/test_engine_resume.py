"""Checkpoint and resume on the real simulator: stop or fault a run, resume it, check the whole record."""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

from airo_mission.backends.base import BackendContext, SensorFrame
from airo_mission.backends.sim.backend import SimBackend as _RealSimBackend
from airo_mission.cli import main
from airo_mission.engine.checkpoint import CHECKPOINT_FILE, ResumeError
from airo_mission.engine.session import backend_options, execute
from airo_mission.engine.signals import StopRequest
from airo_mission.errors import BackendError
from airo_mission.mission.loader import load_mission
from airo_mission.telemetry.recorder import COLUMNS

ROOT = Path(__file__).resolve().parent.parent
SURVEY = ROOT / "missions" / "survey.yaml"
HEADER = ",".join(COLUMNS)

# course D with a detector that never triggers: every attempt misses, the budget runs out
NEVER_TRIGGERS = """\
version: 1
name: d-never
pipe: courses/D
backend:
  sim: {seed: 4}
steps:
  - straight: {distance_m: 0.25}
  - tbranch:
      exit: branch
      trajectory: {alpha_deg: 35, beta_deg: 15, omega_rad_s: 1.6}
      detector: {moving_average: {threshold_deg: 5.0, min_samples: 10}}
      retry: {attempts: 4, backoff_m: 0.25}
  - straight: {distance_m: 0.3}
"""


class StopWhen(StopRequest):
    """A Ctrl-C that arrives ``delay`` polls after ``predicate(run_dir)`` first holds."""

    def __init__(self, run_dir: Path, predicate: Callable[[dict], bool], delay: int = 10) -> None:
        super().__init__()
        self.run_dir, self.predicate, self.delay = run_dir, predicate, delay
        self.armed_at: int | None = None
        self.polls = 0

    @property
    def requested(self) -> bool:
        self.polls += 1
        if self.signum is None and self.armed_at is None:
            path = self.run_dir / CHECKPOINT_FILE
            if path.is_file() and self.predicate(json.loads(path.read_text())):
                self.armed_at = self.polls
        if self.signum is None and self.armed_at is not None and self.polls >= self.armed_at + self.delay:
            self.signum = 2
        return self.signum is not None


def _events(run_dir: Path) -> list[dict]:
    return [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]


def _rows(run_dir: Path) -> list[list[str]]:
    lines = (run_dir / "telemetry.csv").read_text().splitlines()
    assert lines[0] == HEADER
    assert HEADER not in lines[1:], "a second header in the appended telemetry"
    return [line.split(",") for line in lines[1:]]


def _interrupted_survey(run_dir: Path) -> dict:
    stop = StopWhen(run_dir, lambda cp: cp["resume_step"] >= 3)
    first = execute(load_mission(SURVEY), out_dir=run_dir, stop=stop)
    assert first.result == "interrupted" and first.exit_code == 130
    return first.summary


def test_a_stopped_run_resumes_at_its_checkpoint_and_covers_every_step(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    first = _interrupted_survey(run_dir)
    cp = json.loads((run_dir / CHECKPOINT_FILE).read_text())
    k = cp["resume_step"]
    assert k == 3 and cp["reason"] == "step_completed" and cp["mission_sha256"] == first["mission_sha256"]
    assert [s["result"] for s in first["steps"][:k]] == ["completed"] * k
    assert first["steps"][k]["result"] == "interrupted"
    rows_before = len(_rows(run_dir))

    second = execute(load_mission(SURVEY), resume=run_dir)
    s = second.summary
    assert second.exit_code == 0 and s["result"] == "completed"
    assert [st["result"] for st in s["steps"]] == ["completed"] * len(s["steps"])
    # the steps before the checkpoint are the first run's, not run again
    for i in range(k):
        assert s["steps"][i]["started_s"] == first["steps"][i]["started_s"]
        assert s["steps"][i]["duration_s"] == first["steps"][i]["duration_s"]
    # the interrupted step went on where it stopped (engine/resume.py): it keeps its start
    assert s["steps"][k]["started_s"] == first["steps"][k]["started_s"]
    assert json.loads((run_dir / "summary.json").read_text()) == s
    assert s["resumes"][0]["checkpoint"] == cp["seq"] and s["resumes"][0]["step"] == k

    rows = _rows(run_dir)
    assert len(rows) == s["ticks"] > rows_before
    times = [float(r[0]) for r in rows]
    assert all(b > a for a, b in zip(times, times[1:], strict=False)), "time goes on across the seam"
    seam = rows_before
    # the simulated robot is where the run stopped (re-driven to the stop, not back to the checkpoint)
    assert abs(float(rows[seam][12]) - float(rows[seam - 1][12])) < 0.005
    assert float(rows[seam][12]) > cp["distance_m"] + 0.015
    assert rows[seam][1] == f"step{k}"
    whole = execute(load_mission(SURVEY), record=False)
    assert [st["result"] for st in whole.summary["steps"]] == [st["result"] for st in s["steps"]]
    assert abs(float(rows[-1][12]) - whole.summary["distance_m"]) < 0.02  # and ends where the whole run ends
    events = _events(run_dir)
    names = [e["event"] for e in events]
    assert names.count("run_started") == 1 and names.count("resumed") == 1
    assert names.index("interrupted") < names.index("resumed")
    seqs = [e["seq"] for e in events if e["event"] == "checkpoint"]
    assert seqs == list(range(1, len(seqs) + 1))
    assert json.loads((run_dir / CHECKPOINT_FILE).read_text())["seq"] == seqs[-1]
    assert not list(run_dir.glob("*.tmp"))


def test_attempts_carry_over_into_the_resumed_run(tmp_path: Path) -> None:
    mission = tmp_path / "d.yaml"
    mission.write_text(NEVER_TRIGGERS, encoding="utf-8")
    run_dir = tmp_path / "run"
    # stopped in the middle of attempt 2 (after its checkpoint, before it fails)
    stop = StopWhen(run_dir, lambda cp: cp["reason"] == "retry" and cp["resume_attempt"] == 2, delay=20)
    first = execute(load_mission(mission), out_dir=run_dir, stop=stop)
    assert first.result == "interrupted" and first.summary["steps"][1]["attempts"] == 2
    cp = json.loads((run_dir / CHECKPOINT_FILE).read_text())
    assert (cp["resume_step"], cp["resume_attempt"]) == (1, 2)
    assert cp["resume_started_s"] == first.summary["steps"][1]["started_s"]  # the step keeps its start

    second = execute(load_mission(mission), resume=run_dir)
    tb = second.summary["steps"][1]
    assert second.result == "aborted" and tb["attempts"] == 4 and "retries exhausted after 4" in tb["reason"]
    resumed_at = [e["event"] for e in _events(run_dir)].index("resumed")
    armed = [e["attempt"] for e in _events(run_dir)[resumed_at:] if e["event"] == "detector_armed"]
    assert armed == [2, 3, 4]  # attempt 1 is not made again


def test_a_backend_fault_then_resume(tmp_path: Path) -> None:
    class SimBackend(_RealSimBackend):  # the real simulator with its cable cut at frame 150
        def read(self) -> SensorFrame:
            frame = super().read()
            if frame.seq >= 150:  # one lost frame is tolerated (a frameless tick); a cut is not
                raise BackendError("cable cut")
            return frame

    loaded = load_mission(SURVEY)
    ctx = BackendContext(loaded.mission, loaded.pipe, loaded.robot, backend_options(loaded, "sim"))
    run_dir = tmp_path / "run"
    first = execute(loaded, backend=SimBackend.from_context(ctx), out_dir=run_dir)
    assert first.result == "faulted" and first.exit_code == 3
    faulted_step = next(st["index"] for st in first.summary["steps"] if st["result"] == "faulted")
    cp = json.loads((run_dir / CHECKPOINT_FILE).read_text())
    assert cp["resume_step"] == faulted_step
    second = execute(load_mission(SURVEY), resume=run_dir)
    assert second.result == "completed"
    assert len(_rows(run_dir)) == second.summary["ticks"]


def test_a_crash_mid_row_is_trimmed_before_appending(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    _interrupted_survey(run_dir)
    (run_dir / "summary.json").unlink()  # as after SIGKILL: no summary, a half-written row
    with open(run_dir / "telemetry.csv", "a", encoding="utf-8") as f:
        f.write("12.3,step3,TOR")
    with open(run_dir / "events.jsonl", "a", encoding="utf-8") as f:
        f.write('{"t_s": 12.3, "eve')
    result = execute(load_mission(SURVEY), resume=run_dir)
    assert result.result == "completed"
    assert all(len(r) == len(COLUMNS) for r in _rows(run_dir))
    assert len(_events(run_dir)) > 0  # every line parses


def test_an_edited_mission_file_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run_dir = tmp_path / "run"
    _interrupted_survey(run_dir)
    before = {p.name: p.read_bytes() for p in run_dir.iterdir()}
    edited = tmp_path / "survey.yaml"
    (tmp_path / "pipes").mkdir()  # a pipe path must stay inside the mission's folder
    shutil.copy(SURVEY.parent / "pipes" / "survey.yaml", tmp_path / "pipes" / "survey.yaml")
    edited.write_text(SURVEY.read_text() + "# edited\n", encoding="utf-8")
    with pytest.raises(ResumeError, match="not the one this run was made with"):
        execute(load_mission(edited), resume=run_dir)
    assert main(["run", str(edited), "--resume", str(run_dir)]) == 2
    err = capsys.readouterr().err
    assert "sha256" in err and "Traceback" not in err
    assert {p.name: p.read_bytes() for p in run_dir.iterdir()} == before  # nothing touched


def test_resume_refusals_are_clear_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    done = tmp_path / "done"
    assert main(["run", str(SURVEY), "--out", str(done)]) == 0
    capsys.readouterr()
    assert main(["run", str(SURVEY), "--resume", str(done)]) == 2
    assert "nothing to resume" in capsys.readouterr().err
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main(["run", str(SURVEY), "--resume", str(empty)]) == 2
    assert "checkpoint.json" in capsys.readouterr().err
    assert main(["run", str(SURVEY), "--resume", str(tmp_path / "missing")]) == 2
    assert main(["run", str(SURVEY), "--resume", str(done), "--out", str(tmp_path / "x")]) == 2
    assert "--out" in capsys.readouterr().err
    (done / "summary.json").unlink()
    good = json.loads((done / CHECKPOINT_FILE).read_text())
    damaged = [
        "{not json",
        json.dumps({**good, "version": 99}),
        json.dumps({**good, "resume_step": 1, "n_steps": "many"}),
        json.dumps({**good, "resume_step": 1, "seq": "x"}),
        json.dumps([1, 2]),
    ]
    for text in damaged:
        (done / CHECKPOINT_FILE).write_text(text, encoding="utf-8")
        assert main(["run", str(SURVEY), "--resume", str(done)]) == 2
        err = capsys.readouterr().err
        assert "Traceback" not in err and CHECKPOINT_FILE in err
    assert main(["run", str(SURVEY), "--emulate", "--out", str(tmp_path / "e")]) == 2
    assert "--backend can" in capsys.readouterr().err
    assert not (tmp_path / "e").exists()


def test_resume_refuses_telemetry_with_another_column_layout(tmp_path: Path) -> None:
    """A run written by an older version (14 columns, no detector_statistic) is not appended to."""
    run_dir = tmp_path / "run"
    _interrupted_survey(run_dir)
    path = run_dir / "telemetry.csv"
    lines = path.read_text().splitlines()
    path.write_text("\n".join(",".join(line.split(",")[:14]) for line in lines) + "\n")
    before = path.read_text()
    with pytest.raises(ResumeError, match="columns of another airo-mission version"):
        execute(load_mission(SURVEY), resume=run_dir)
    assert path.read_text() == before  # nothing appended


def test_resume_with_another_backend_is_refused(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    _interrupted_survey(run_dir)
    with pytest.raises(ResumeError, match="made with the sim backend, not can") as err:
        execute(load_mission(SURVEY), backend_name="can", resume=run_dir)
    # the message gives the exact command line that resumes it
    assert f"airo-mission run {SURVEY} --resume {run_dir} --backend sim" in str(err.value)


def test_cli_resume_prints_the_whole_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run_dir = tmp_path / "run"
    _interrupted_survey(run_dir)
    assert main(["run", str(SURVEY), "--resume", str(run_dir), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["result"] == "completed" and doc["seed"] == 11
    assert doc == json.loads((run_dir / "summary.json").read_text())


def test_a_resumed_run_can_be_stopped_and_resumed_again(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    execute(load_mission(SURVEY), out_dir=run_dir, stop=StopWhen(run_dir, lambda cp: cp["resume_step"] >= 2))
    (run_dir / "frames.blf").write_bytes(b"segment 1")  # as a CAN backend would leave it
    second = execute(
        load_mission(SURVEY), resume=run_dir, stop=StopWhen(run_dir, lambda cp: cp["resume_step"] >= 5)
    )
    assert second.result == "interrupted"
    (run_dir / "frames.blf").write_bytes(b"segment 2")
    third = execute(load_mission(SURVEY), resume=run_dir)
    s = third.summary
    assert s["result"] == "completed" and [r["step"] for r in s["resumes"]] == [2, 5]
    assert (run_dir / "frames.part1.blf").read_bytes() == b"segment 1"
    assert (run_dir / "frames.part2.blf").read_bytes() == b"segment 2"
    assert len(_rows(run_dir)) == s["ticks"]
    whole = execute(load_mission(SURVEY), record=False)
    # each stopped step went on where it stopped: the same durations but for the tick of each re-entry
    for got, want in zip(s["steps"], whole.summary["steps"], strict=True):
        assert abs(got["duration_s"] - want["duration_s"]) <= 0.1 + 1e-9, (got, want)


def test_the_emulators_simulator_is_re_driven_to_where_the_run_stopped(tmp_path: Path) -> None:
    """`run --backend can --emulate --resume`: the emulated robot starts where the stopped run left it."""
    from airo_mission.backends.can.sil import SilCanBackend
    from airo_mission.commands.run import emulated_can_backend

    run_dir = tmp_path / "run"
    _interrupted_survey(run_dir)
    cp = json.loads((run_dir / CHECKPOINT_FILE).read_text())
    backend = emulated_can_backend(load_mission(SURVEY), run_dir, resume=run_dir)
    assert isinstance(backend, SilCanBackend)  # not opened: no bus, no emulator thread yet
    stopped = float(_rows(run_dir)[-1][12])
    assert stopped > cp["distance_m"] + 0.015  # the stop is past the checkpoint
    truth = backend.sim.ground_truth()
    assert truth is not None
    assert stopped - 0.01 < truth["position_m"] < stopped + 0.02
    assert abs(backend.sim.read().odometry_m - stopped) < 0.005


# ------------------------------------------------------------------ a checkpoint that was tampered with


def _tamper(run_dir: Path, change: Callable[[dict], None], *, rechecksum: bool) -> None:
    from airo_mission.engine.checkpoint import checksum

    path = run_dir / CHECKPOINT_FILE
    doc = json.loads(path.read_text())
    change(doc)
    if rechecksum:
        doc["sha256"] = checksum(doc)
    path.write_text(json.dumps(doc))


def _skip_a_step(doc: dict) -> None:
    doc["resume_step"] += 1


def _nan_time(doc: dict) -> None:
    doc["t_s"] = float("nan")


@pytest.mark.parametrize(
    ("change", "rechecksum", "message"),
    [
        (_skip_a_step, False, "checksum mismatch"),  # edited by hand
        (_skip_a_step, True, "does not match the run's events"),  # edited with the checksum recomputed
        (_nan_time, True, "out of range|unreadable|damaged"),
    ],
)
def test_a_tampered_checkpoint_is_refused_and_nothing_changes(
    tmp_path: Path, change: Callable[[dict], None], rechecksum: bool, message: str
) -> None:
    run_dir = tmp_path / "run"
    _interrupted_survey(run_dir)
    _tamper(run_dir, change, rechecksum=rechecksum)
    before = {p.name: p.read_bytes() for p in run_dir.iterdir()}
    with pytest.raises(ResumeError, match=message):
        execute(load_mission(SURVEY), resume=run_dir)
    assert {p.name: p.read_bytes() for p in run_dir.iterdir()} == before


def test_a_checkpoint_that_is_not_the_runs_last_is_refused(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    _interrupted_survey(run_dir)
    # an older (valid, checksummed) checkpoint put back: the events say the run got further
    def older(doc: dict) -> None:
        doc["seq"] -= 2
        doc["resume_step"] -= 1
    _tamper(run_dir, older, rechecksum=True)
    with pytest.raises(ResumeError, match="does not match the run's events"):
        execute(load_mission(SURVEY), resume=run_dir)


def test_a_checkpoint_and_events_edited_together_still_cannot_skip_a_step(tmp_path: Path) -> None:
    from airo_mission.engine.checkpoint import checksum

    run_dir = tmp_path / "run"
    _interrupted_survey(run_dir)
    _tamper(run_dir, _skip_a_step, rechecksum=True)
    cp = json.loads((run_dir / CHECKPOINT_FILE).read_text())
    lines = (run_dir / "events.jsonl").read_text().splitlines()
    last = max(i for i, x in enumerate(lines) if '"checkpoint"' in x)
    doc = json.loads(lines[last])
    doc["resume_step"] = cp["resume_step"]
    lines[last] = json.dumps(doc)
    (run_dir / "events.jsonl").write_text("\n".join(lines) + "\n")
    assert cp["sha256"] == checksum(cp)
    with pytest.raises(ResumeError, match=r"resumes at step 4 but step 3 did not complete \(interrupted\)"):
        execute(load_mission(SURVEY), resume=run_dir)
