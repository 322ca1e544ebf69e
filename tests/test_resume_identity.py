"""A run's identity on resume: the first segment's settings again, a changed input refused by name.

Each case is one that main 9709898 got wrong: ``--resume`` dropped the first
segment's ``--detector``/``--set`` (cusum, then moving_average, in one run),
accepted an edited pipe file (and overwrote the run's pipe.yaml with it),
refused a BOM mission's own copy, could not resume past an operator retry,
and let event time run back after the telemetry tail was lost.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest

from airo_mission.campaign.sweep import apply_parameter
from airo_mission.cli import main
from airo_mission.engine.checkpoint import ResumeError
from airo_mission.engine.session import execute
from airo_mission.engine.signals import StopRequest
from airo_mission.mission.loader import load_mission
from airo_mission.values import parse_detector

ROOT = Path(__file__).resolve().parent.parent
TOLERANCE_M = 0.02


class StopAtRow(StopRequest):
    """A Ctrl-C after ``rows`` telemetry rows (an observer of the run)."""

    def __init__(self, rows: int) -> None:
        super().__init__()
        self.limit, self.rows = rows, 0

    def row(self, row: Any) -> None:
        self.rows += 1
        if self.rows >= self.limit:
            self.signum = 2


def _events(run_dir: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]


def _course(tmp_path: Path, name: str = "D") -> Path:
    """A copy of course D's mission beside a copy of its pipe file (so the test can edit the pipe)."""
    (tmp_path / "pipes").mkdir(exist_ok=True)
    text = (ROOT / "missions" / "course-D.yaml").read_text(encoding="utf-8")
    pipe = ROOT / "airo_mission" / "mission" / "courses" / f"{name}.yaml"
    shutil.copy(pipe, tmp_path / "pipes" / "d.yaml")
    path = tmp_path / "d.yaml"
    path.write_text(text.replace(f"pipe: courses/{name}", "pipe: pipes/d.yaml"), encoding="utf-8")
    return path


def _first_segment(mission: Path, run_dir: Path, rows: int = 150) -> dict[str, Any]:
    """dry-run --detector cusum:... --set omega_rad_s=1.5, stopped by Ctrl-C (built as the CLI builds it)."""
    spec = "cusum:threshold_sigma=4.0,drift_sigma=1.5"
    loaded = apply_parameter(load_mission(mission), "omega_rad_s", 1.5)
    stop = StopAtRow(rows)
    first = execute(loaded, out_dir=run_dir, stop=stop, observers=[stop], detector_override=parse_detector(spec),
                    overrides={"detector": spec, "sets": ["omega_rad_s=1.5"]})
    assert first.summary["result"] == "interrupted"
    return first.summary


def test_a_resume_goes_on_with_the_first_segments_detector_and_sets(tmp_path: Path, capsys) -> None:
    mission = _course(tmp_path)
    run_dir = tmp_path / "run"
    first = _first_segment(mission, run_dir)
    assert first["inputs"]["overrides"] == {"detector": "cusum:threshold_sigma=4.0,drift_sigma=1.5",
                                            "sets": ["omega_rad_s=1.5"]}
    assert main(["run", str(mission), "--resume", str(run_dir), "--json"]) in (0, 1)
    summary = json.loads(capsys.readouterr().out)
    assert summary["inputs"] == first["inputs"]
    armed = [e for e in _events(run_dir) if e["event"] == "detector_armed"]
    assert armed and {e["detector"] for e in armed} == {"cusum"}, "the resumed segment ran another detector"
    cp = json.loads((run_dir / "checkpoint.json").read_text())
    assert cp["inputs"] == first["inputs"] and cp["segment"] == 1 and cp["run_id"] == first["run_id"]


def test_a_changed_pipe_file_is_refused_by_name_and_the_run_is_left_as_it_was(tmp_path: Path, capsys) -> None:
    mission = _course(tmp_path)
    run_dir = tmp_path / "run"
    _first_segment(mission, run_dir)
    pipe = tmp_path / "pipes" / "d.yaml"
    pipe.write_text(pipe.read_text(encoding="utf-8").replace("length_m: 0.5", "length_m: 0.55", 1), encoding="utf-8")
    before = {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()}
    assert main(["run", str(mission), "--resume", str(run_dir)]) == 2
    err = capsys.readouterr().err
    assert "the pipe file pipes/d.yaml changed since the run" in err and "Traceback" not in err
    assert {p.name: p.read_bytes() for p in run_dir.iterdir() if p.is_file()} == before


def test_another_set_on_resume_is_refused_naming_the_parameter(tmp_path: Path) -> None:
    mission = _course(tmp_path)
    run_dir = tmp_path / "run"
    _first_segment(mission, run_dir)
    loaded = apply_parameter(load_mission(mission), "omega_rad_s", 1.2)
    spec = "cusum:threshold_sigma=4.0,drift_sigma=1.5"
    with pytest.raises(ResumeError, match=r"override sets.*omega_rad_s=1\.5.*omega_rad_s=1\.2"):
        execute(loaded, resume=run_dir, detector_override=parse_detector(spec),
                overrides={"detector": spec, "sets": ["omega_rad_s=1.2"]})
    with pytest.raises(ResumeError, match=r"detector of step 1"):
        execute(apply_parameter(load_mission(mission), "omega_rad_s", 1.5), resume=run_dir,
                detector_override=parse_detector("moving_average:threshold_deg=1.0"),
                overrides={"detector": "moving_average:threshold_deg=1.0", "sets": ["omega_rad_s=1.5"]})


def test_a_bom_mission_resumes_from_its_own_copy(tmp_path: Path, capsys) -> None:
    mission = tmp_path / "bom.yaml"
    text = (ROOT / "missions" / "course-A.yaml").read_text(encoding="utf-8")
    mission.write_bytes(b"\xef\xbb\xbf" + text.replace("\n", "\r\n").encode("utf-8"))
    run_dir = tmp_path / "run"
    stop = StopAtRow(120)
    first = execute(load_mission(mission), out_dir=run_dir, stop=stop, observers=[stop])
    assert first.summary["result"] == "interrupted"
    assert (run_dir / "mission.yaml").read_bytes() == mission.read_bytes()  # the file's bytes, BOM and CRLF kept
    assert main(["run", str(run_dir / "mission.yaml"), "--resume", str(run_dir), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["result"] == "completed"


#: operator scripts on course D whose commands are all accepted: a retry in the approach, a hold and its resume
#: in the first straight (course D allows no skip of its steps)
OPERATOR_SCRIPTS = {
    "retry": "- {at_s: 8.0, command: retry}\n",
    "hold": "- {at_s: 2.0, command: hold}\n- {at_s: 4.0, command: resume}\n",
}


@pytest.mark.parametrize("name", sorted(OPERATOR_SCRIPTS))
def test_a_run_resumes_past_an_operator_command(name: str, tmp_path: Path) -> None:
    """Stopped after the command, resumed without the script: the record's commands are re-driven, not re-sent."""
    mission = ROOT / "missions" / "course-D.yaml"
    script = tmp_path / "ops.yaml"
    script.write_text(OPERATOR_SCRIPTS[name], encoding="utf-8")
    from airo_mission.engine.operator_script import load_operator_script

    whole = execute(load_mission(mission), out_dir=tmp_path / "whole", operator_script=load_operator_script(script))
    decided = [e for e in whole.events if e["event"] == "operator_command"]
    assert decided and all(e["accepted"] for e in decided), decided  # else the test would mean nothing
    run_dir = tmp_path / "run"
    stop = StopAtRow(int(whole.summary["ticks"] * 0.7))
    first = execute(load_mission(mission), out_dir=run_dir, stop=stop, observers=[stop],
                    operator_script=load_operator_script(script))
    assert first.summary["result"] == "interrupted"
    cp = json.loads((run_dir / "checkpoint.json").read_text())
    assert [c["command"] for c in cp["commands"]] == [e["command"] for e in decided]
    second = execute(load_mission(mission), resume=run_dir).summary
    assert second["result"] == whole.summary["result"], second["reason"]
    assert [(s["result"], s["attempts"]) for s in second["steps"]] == [
        (s["result"], s["attempts"]) for s in whole.summary["steps"]]
    assert abs(second["distance_m"] - whole.summary["distance_m"]) < TOLERANCE_M
    events = _events(run_dir)
    assert len([e for e in events if e["event"] == "operator_command"]) == len(decided)  # none sent again


def test_event_time_goes_on_after_the_telemetry_tail_was_lost(tmp_path: Path) -> None:
    mission = ROOT / "missions" / "course-A.yaml"
    run_dir = tmp_path / "run"
    stop = StopAtRow(300)
    execute(load_mission(mission), out_dir=run_dir, stop=stop, observers=[stop])
    lines = (run_dir / "telemetry.csv").read_text().splitlines(keepends=True)
    (run_dir / "telemetry.csv").write_text("".join(lines[:100]))  # 10 s of rows lost, the events kept
    second = execute(load_mission(mission), resume=run_dir)
    assert second.summary["result"] == "completed"
    t = [e["t_s"] for e in _events(run_dir)]
    assert all(b >= a for a, b in zip(t, t[1:], strict=False)), "event time runs back"
