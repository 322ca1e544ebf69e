"""Run-directory claim and lock: one writer per run directory, readers refuse a live run (issue 19)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from airo_mission.cli import main
from airo_mission.engine.signals import StopRequest
from airo_mission.errors import ConfigError
from airo_mission.telemetry.run_lock import (
    claim_existing,
    claim_run_dir,
    ensure_not_live,
    is_live,
)

ROOT = Path(__file__).resolve().parent.parent
SURVEY = ROOT / "missions" / "survey.yaml"
COURSE_A = ROOT / "missions" / "course-A.yaml"
COURSE_B = ROOT / "missions" / "course-B.yaml"


def test_a_claimed_directory_cannot_be_claimed_again_until_released(tmp_path: Path) -> None:
    out = tmp_path / "run"
    first = claim_run_dir(out, "m")
    assert first.path == out and out.is_dir() and is_live(out)
    with pytest.raises(ConfigError, match="locked"):
        claim_run_dir(out, "m")
    with pytest.raises(ConfigError, match="locked"):
        claim_existing(out)
    (out / "telemetry.csv").write_text("t_s\n")
    first.release()
    first.release()  # idempotent
    assert not is_live(out)
    with pytest.raises(ConfigError, match="not empty"):
        claim_run_dir(out, "m")
    with claim_existing(out) as again:  # a resume takes the finished run
        assert is_live(out) and again.held
    assert not is_live(out)


def test_a_claim_that_made_its_directory_and_wrote_nothing_leaves_nothing(tmp_path: Path) -> None:
    out = tmp_path / "deep" / "run"
    with claim_run_dir(out, "m"):
        assert out.is_dir()
    assert not (tmp_path / "deep").exists()  # a refused run leaves no empty run directory, nor its parents
    existing = tmp_path / "mine"
    existing.mkdir()
    with claim_run_dir(existing, "m"):
        pass
    assert existing.is_dir()  # the user's own empty directory is kept


def test_a_default_run_directory_taken_meanwhile_moves_on_to_the_next_name(tmp_path: Path) -> None:
    with claim_run_dir(None, "m", tmp_path) as a, claim_run_dir(None, "m", tmp_path) as b:
        assert a.path != b.path and a.path.parent == b.path.parent == tmp_path


def test_ensure_not_live_and_its_message(tmp_path: Path) -> None:
    out = tmp_path / "run"
    with claim_run_dir(out, "m"):
        with pytest.raises(ConfigError) as err:
            ensure_not_live(out, what="plot")
    assert str(err.value).startswith(f"plot {out}: a run in another process is writing it")
    ensure_not_live(out)  # released: fine
    ensure_not_live(tmp_path / "missing")  # not a directory: the reader's own checks report it


def test_claim_refuses_a_file_and_a_missing_resume_directory(tmp_path: Path) -> None:
    f = tmp_path / "file"
    f.write_text("x")
    with pytest.raises(ConfigError, match="not a directory"):
        claim_run_dir(f, "m")
    with pytest.raises(ConfigError, match="no such directory"):
        claim_existing(tmp_path / "nope")


def test_summarize_and_resume_refuse_a_live_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert main(["dry-run", str(SURVEY), "--out", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()
    with claim_existing(out):  # stands for a run still writing the directory
        assert main(["summarize", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "summarize" in err and "locked" in err
        assert main(["run", str(SURVEY), "--resume", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "--resume" in err and "locked" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # nothing touched
    assert main(["summarize", str(out), "--json"]) == 0  # released: works


_RACER = """
import sys, time
from pathlib import Path
from airo_mission.cli import main
import airo_mission.commands.dry_run, airo_mission.engine.runner  # everything imported before the start
ready, go = Path(sys.argv[1] + ".ready-" + str(__import__("os").getpid())), Path(sys.argv[1])
ready.write_text("")
while not go.exists():
    time.sleep(0.002)
sys.exit(main(sys.argv[2:]))
"""


def test_processes_racing_for_one_out_directory_give_exactly_one_winner(tmp_path: Path) -> None:
    out = tmp_path / "shared-out"
    go = tmp_path / "go"
    missions = [COURSE_A, COURSE_B, SURVEY, COURSE_A, COURSE_B, SURVEY]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _RACER, str(go), "dry-run", str(m), "--out", str(out), "--json"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path, env=env,
        )
        for m in missions
    ]
    deadline = time.monotonic() + 120
    while len(list(tmp_path.glob("go.ready-*"))) < len(procs) and time.monotonic() < deadline:
        time.sleep(0.01)  # every racer has imported everything and polls for the start signal
    go.write_text("")
    results = [(m, p, *p.communicate(timeout=300)) for m, p in zip(missions, procs, strict=True)]
    winners = [(m, out_text) for m, p, out_text, _ in results if p.returncode != 2]
    losers = [(p.returncode, err) for _, p, _, err in results if p.returncode == 2]
    assert len(winners) == 1, [(p.returncode, err) for _, p, _, err in results]
    assert len(losers) == len(missions) - 1
    for _code, err in losers:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("airo-mission: error: --out"), err
        assert "Traceback" not in err
    mission, stdout = winners[0]
    summary = json.loads(stdout)
    assert sorted(p.name for p in out.iterdir()) == ["checkpoint.json", "events.jsonl", "mission.yaml",
                                                      "observations.csv", "observations.json", "pipe.yaml",
                                                      "run.mcap", "summary.json", "telemetry.csv"]
    assert (out / "mission.yaml").read_text() == mission.read_text()
    assert json.loads((out / "summary.json").read_text()) == summary
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    assert sum(1 for e in events if e["event"] == "run_started") == 1
    rows = (out / "telemetry.csv").read_text().splitlines()
    assert len(rows) - 1 == summary["ticks"]


def test_campaign_out_follows_the_same_refusal_rule(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "camp"
    out.mkdir()
    (out / "campaign.json").write_text('{"keep": true}\n')
    code = main(["campaign", str(SURVEY), "--trials", "1", "--jobs", "1", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and f"--out {out}: directory exists and is not empty" in err
    assert (out / "campaign.json").read_text() == '{"keep": true}\n'
    with claim_run_dir(tmp_path / "live", "x"):
        assert main(["campaign", str(SURVEY), "--trials", "1", "--jobs", "1", "--out", str(tmp_path / "live")]) == 2
        assert "locked" in capsys.readouterr().err


class _StopAfterStep(StopRequest):
    """A Ctrl-C once the checkpoint says step ``step`` is under way (a run to resume)."""

    def __init__(self, run_dir: Path, step: int) -> None:
        super().__init__()
        self.run_dir, self.step = run_dir, step

    @property
    def requested(self) -> bool:
        path = self.run_dir / "checkpoint.json"
        if self.signum is None and path.is_file() and json.loads(path.read_text())["resume_step"] >= self.step:
            self.signum = 2
        return self.signum is not None


def test_processes_racing_to_resume_one_run_give_exactly_one_resume(tmp_path: Path) -> None:
    from airo_mission.engine.session import execute
    from airo_mission.mission.loader import load_mission

    run_dir = tmp_path / "run"
    first = execute(load_mission(SURVEY), out_dir=run_dir, stop=_StopAfterStep(run_dir, 3))
    assert first.result == "interrupted"
    go = tmp_path / "go"
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _RACER, str(go), "run", str(SURVEY), "--resume", str(run_dir), "--json"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
        )
        for _ in range(4)
    ]
    deadline = time.monotonic() + 120
    while len(list(tmp_path.glob("go.ready-*"))) < len(procs) and time.monotonic() < deadline:
        time.sleep(0.01)
    go.write_text("")
    results = [(p, *p.communicate(timeout=300)) for p in procs]
    winners = [out for p, out, _ in results if p.returncode == 0]
    assert len(winners) == 1, [(p.returncode, err) for p, _, err in results]
    for p, _, err in results:
        if p.returncode != 0:
            assert p.returncode == 2 and len(err.strip().splitlines()) == 1 and "--resume" in err, err
    assert json.loads(winners[0])["result"] == "completed"
    events = [json.loads(line) for line in (run_dir / "events.jsonl").read_text().splitlines()]
    assert sum(1 for e in events if e["event"] == "resumed") == 1
    times = [float(line.split(",")[0]) for line in (run_dir / "telemetry.csv").read_text().splitlines()[1:]]
    assert all(b > a for a, b in zip(times, times[1:], strict=False))  # one writer: time never runs back


def test_resume_with_other_backend_flags_prints_the_exact_command(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from airo_mission.commands.run import _backend_flags
    from airo_mission.engine.session import execute
    from airo_mission.mission.loader import load_mission

    run_dir = tmp_path / "run"
    execute(load_mission(SURVEY), out_dir=run_dir, stop=_StopAfterStep(run_dir, 3))
    assert main(["run", str(SURVEY), "--resume", str(run_dir), "--backend", "can"]) == 2
    line = capsys.readouterr().err.strip()
    assert line.endswith(f"resume it with: airo-mission run {SURVEY} --resume {run_dir} --backend sim")
    assert _backend_flags("can-emulated") == ["--backend", "can", "--emulate"]
    assert _backend_flags("can") == ["--backend", "can"] and _backend_flags("SimBackend") is None
    assert main(["run", str(SURVEY), "--resume", str(run_dir), "--backend", "sim"]) == 0  # the printed command works
