"""Operator scripts on the command line: dry-run and the whole CAN path give the same step results."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from airo_mission.cli import main
from airo_mission.telemetry.rows import COLUMNS

ROOT = Path(__file__).resolve().parent.parent
HOLD = "- {at_s: 7.0, command: hold}\n- {at_s: 12.0, command: resume}\n- {at_s: 8.0, command: note, args: {text: looked}}\n"


def _short_course_a(tmp_path: Path) -> Path:
    text = (ROOT / "missions" / "course-A.yaml").read_text().replace("{distance_m: 0.3}", "{distance_m: 0.05}")
    path = tmp_path / "a.yaml"
    path.write_text(text)
    return path


def test_a_bad_operator_script_is_exit_2_with_positions_and_no_run_directory(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    script = tmp_path / "ops.yaml"
    script.write_text("- {at_s: 1, command: hold}\n- {at_s: 2, command: jump}\n")
    out = tmp_path / "run"
    assert main(["dry-run", str(ROOT / "missions" / "course-A.yaml"), "--operator-script", str(script),
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{script}:2:" in err and "unknown operator command 'jump'" in err
    assert not out.exists()


@pytest.mark.slow
def test_the_same_script_over_can_gives_the_same_step_results(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mission = _short_course_a(tmp_path)
    script = tmp_path / "ops.yaml"
    script.write_text(HOLD)
    args = ["--operator-script", str(script), "--json"]
    assert main(["dry-run", str(mission), "--out", str(tmp_path / "dry"), *args]) == 0
    dry = json.loads(capsys.readouterr().out)
    assert main(["run", str(mission), "--backend", "can", "--emulate", "--out", str(tmp_path / "can"), *args]) == 0
    can = json.loads(capsys.readouterr().out)
    assert [(s["kind"], s["result"], s["attempts"]) for s in can["steps"]] == [
        (s["kind"], s["result"], s["attempts"]) for s in dry["steps"]
    ]
    for run in ("dry", "can"):
        events = [json.loads(x) for x in (tmp_path / run / "events.jsonl").read_text().splitlines()]
        ops = [(e["command"], e["accepted"]) for e in events if e["event"] == "operator_command"]
        assert ops == [("hold", True), ("note", True), ("resume", True)], run
        hold = next(e for e in events if e["event"] == "hold_ended")
        assert hold["held_s"] == pytest.approx(5.0, abs=0.051), run
        rows = [r.split(",") for r in (tmp_path / run / "telemetry.csv").read_text().splitlines()[1:]]
        i_t, i_v = COLUMNS.index("t_s"), COLUMNS.index("speed_mps")
        start = next(e["t_s"] for e in events if e["event"] == "hold_started")
        held = [r for r in rows if start + 0.1 < float(r[i_t]) < hold["t_s"]]
        assert len(held) >= 90 and all(abs(float(r[i_v])) < 1e-3 for r in held), run
