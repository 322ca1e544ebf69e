"""The dry-run / run / plot commands: exit codes, --json, --out, signals."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from airo_mission.cli import main
from airo_mission.telemetry.recorder import COLUMNS

ROOT = Path(__file__).resolve().parent.parent
COURSE_B = ROOT / "missions" / "course-B.yaml"
SURVEY = ROOT / "missions" / "survey.yaml"

LONG_MISSION = """\
version: 1
name: long-dwell
backend:
  sim: {seed: 3}
steps:
  - straight: {distance_m: 0.05}
  - inspect: {label: "a long look", dwell_s: 3000}
"""


def test_dry_run_json_prints_exactly_the_summary(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    code = main(["dry-run", str(SURVEY), "--seed", "5", "--out", str(out), "--json"])
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert code == 0 and doc["result"] == "completed" and doc["seed"] == 5
    assert doc == json.loads((out / "summary.json").read_text())
    assert "survey: completed" in captured.err
    for name in ("mission.yaml", "telemetry.csv", "events.jsonl", "summary.json"):
        assert (out / name).is_file()
    assert (out / "mission.yaml").read_text() == SURVEY.read_text()


def test_run_uses_the_named_backend(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["run", str(SURVEY), "--backend", "sim", "--out", str(tmp_path / "r")])
    out = capsys.readouterr().out
    assert code == 0 and "completed" in out
    assert main(["run", str(COURSE_B), "--backend", "simm", "--out", str(tmp_path / "r2")]) == 2
    assert "did you mean 'sim'" in capsys.readouterr().err


def test_a_non_empty_out_directory_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "busy"
    out.mkdir()
    (out / "keep.txt").write_text("x")
    assert main(["dry-run", str(COURSE_B), "--out", str(out)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


def test_an_invalid_mission_gives_positioned_errors_and_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nname: bad\nsteps:\n  - straight: {distance_m: -1}\n")
    assert main(["dry-run", str(bad), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert f"{bad}:4:" in captured.err


def test_aborted_mission_exits_1(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = COURSE_B.read_text().replace("threshold_deg: 1.0", "threshold_deg: 5.0")
    assert "threshold_deg: 5.0" in text
    path = tmp_path / "never.yaml"
    path.write_text(text)
    assert main(["dry-run", str(path), "--out", str(tmp_path / "run"), "--json"]) == 1
    assert json.loads(capsys.readouterr().out)["result"] == "aborted"


def test_plot_writes_a_png(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    assert main(["dry-run", str(COURSE_B), "--out", str(run)]) in (0, 1)
    png = tmp_path / "fig13.png"
    assert main(["plot", str(run), "-o", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(["plot", str(tmp_path / "nope")]) == 2


@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signals_brake_flush_and_exit(tmp_path: Path, sig: signal.Signals, code: int) -> None:
    mission = tmp_path / "long.yaml"
    mission.write_text(LONG_MISSION)
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "airo_mission.cli", "dry-run", str(mission), "--out", str(out), "--json"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    events = out / "events.jsonl"
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:  # wait until the inspection has started
        if events.exists() and "inspection_started" in events.read_text():
            break
        time.sleep(0.05)
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == code, stderr.decode()
    doc = json.loads(stdout)
    assert doc["result"] == "interrupted" and doc["exit_code"] == code
    assert json.loads((out / "summary.json").read_text())["result"] == "interrupted"
    lines = events.read_text().splitlines()
    assert json.loads(lines[-1])["event"] == "run_ended" and json.loads(lines[-1])["result"] == "interrupted"
    assert [json.loads(x) for x in lines if '"transition"' in x][-1]["to"] == "interrupted"
    assert len((out / "telemetry.csv").read_text().splitlines()) - 1 == doc["ticks"]


def test_a_killed_run_keeps_its_telemetry_up_to_the_last_flush(tmp_path: Path) -> None:
    mission = tmp_path / "long.yaml"
    mission.write_text(LONG_MISSION)
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [sys.executable, "-m", "airo_mission.cli", "dry-run", str(mission), "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    telemetry = out / "telemetry.csv"
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        if telemetry.exists() and len(telemetry.read_text().splitlines()) > 200:
            break
        time.sleep(0.05)
    proc.kill()  # no handler runs: only what was flushed survives
    proc.wait(timeout=30)
    assert not (out / "summary.json").exists()
    lines = telemetry.read_text().splitlines()
    assert len(lines) > 200
    for line in lines[1:-1]:
        assert len(line.split(",")) == len(COLUMNS)
    events = [json.loads(x) for x in (out / "events.jsonl").read_text().splitlines()]
    assert any(e["event"] == "inspection_started" for e in events)
    # the plot command still reads the truncated run
    assert main(["plot", str(out), "-o", str(tmp_path / "p.png")]) == 0


def test_run_over_can_with_the_emulator_matches_the_dry_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The one real-time test here (~17 s): course A with a shorter last straight, over CAN."""
    text = (ROOT / "missions" / "course-A.yaml").read_text().replace("{distance_m: 0.3}", "{distance_m: 0.05}")
    mission = tmp_path / "a.yaml"
    mission.write_text(text, encoding="utf-8")
    assert main(["dry-run", str(mission), "--out", str(tmp_path / "dry"), "--json"]) == 0
    dry = json.loads(capsys.readouterr().out)
    assert main(["run", str(mission), "--backend", "can", "--emulate", "--out", str(tmp_path / "can"), "--json"]) == 0
    can = json.loads(capsys.readouterr().out)
    assert can["result"] == dry["result"] == "completed"
    assert can["backend"] == "can-emulated" and dry["backend"] == "sim" and can["seed"] == dry["seed"]
    assert [(s["kind"], s["result"], s["attempts"]) for s in can["steps"]] == [
        (s["kind"], s["result"], s["attempts"]) for s in dry["steps"]
    ]
    (d_can,), (d_dry,) = can["steps"][1]["detections"], dry["steps"][1]["detections"]
    assert abs(d_can["t_s"] - d_dry["t_s"]) <= 0.05 + 1e-9  # within one tick
    assert (tmp_path / "can" / "frames.blf").is_file() and (tmp_path / "can" / "checkpoint.json").is_file()


def test_dry_run_detector_replaces_the_missions_detector(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    code = main(["dry-run", str(ROOT / "missions" / "course-D.yaml"), "--out", str(out),
                 "--detector", "sea_torque:threshold_sigma=4.0"])
    capsys.readouterr()
    assert code == 0
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    armed = [e for e in events if e["event"] == "detector_armed"]
    assert armed and {e["detector"] for e in armed} == {"sea_torque"}
    assert all(e["params"]["threshold_sigma"] == 4.0 for e in armed)
    detections = [e for e in events if e["event"] == "detection"]
    assert detections and detections[0]["detector"] == "sea_torque"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--detector", "sea_torqe"], "airo-mission: error: unknown detector 'sea_torqe' (did you mean 'sea_torque'?)"),
        (["--detector", "cusum:threshold_sigma=x"], "threshold_sigma"),
        (["--detector", "cusum:threshold_sigma"], "--detector parameter expects k=v"),
    ],
)
def test_dry_run_bad_detector_exits_2_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, args: list[str], message: str
) -> None:
    monkeypatch.chdir(tmp_path)
    code = main(["dry-run", str(COURSE_B), *args])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "runs").exists()


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["dry-run", str(COURSE_B), "-o", "somewhere"], "airo-mission dry-run: error: unrecognized arguments: -o somewhere"),
        (["campaign", str(COURSE_B), "--trials", "2", "--jobz", "3"],
         "airo-mission campaign: error: unrecognized arguments: --jobz 3"),
        (["--bogus"], "airo-mission: error: unrecognized arguments: --bogus"),
    ],
)
def test_an_unknown_option_is_reported_with_its_sub_commands_usage(
    capsys: pytest.CaptureFixture[str], argv: list[str], message: str
) -> None:
    with pytest.raises(SystemExit) as caught:
        main(argv)
    err = capsys.readouterr().err
    assert caught.value.code == 2
    assert message in err
    command = argv[0] if not argv[0].startswith("-") else ""
    assert f"usage: airo-mission {command}".rstrip() in err
