"""``campaign`` under SIGTERM/SIGINT: workers stopped (no orphans), finished trials kept (issue 19)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from airo_mission.campaign.executors import default_jobs
from airo_mission.cli import main

MISSIONS = Path(__file__).resolve().parent.parent / "missions"
COURSE_D = MISSIONS / "course-D.yaml"


def _children(pid: int) -> set[int]:
    """Processes whose parent is ``pid`` (Linux /proc; no extra dependency)."""
    out = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:
            continue
        fields = stat[stat.rindex(")") + 2 :].split()
        if int(fields[1]) == pid:
            out.add(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return state[state.rindex(")") + 2] != "Z"


def _wait_for(predicate, what: str, limit_s: float = 60.0) -> None:  # noqa: ANN001
    deadline = time.monotonic() + limit_s
    while not predicate():
        if time.monotonic() > deadline:
            pytest.fail(f"gave up waiting for {what}")
        time.sleep(0.05)


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="needs Linux /proc to see worker processes")
@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_a_signal_stops_the_workers_and_keeps_the_finished_trials(tmp_path: Path, sig: int, code: int) -> None:
    out = tmp_path / "camp"
    proc = subprocess.Popen(
        [sys.executable, "-m", "airo_mission.cli", "campaign", str(COURSE_D), "--trials", "5000",
         "--jobs", "2", "--jobs-force", "--json", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
    )
    try:
        _wait_for(lambda: len(_children(proc.pid)) >= 2, "two worker processes")
        workers = _children(proc.pid)
        time.sleep(3.0)  # let some batches finish (the test holds whether or not any did)
        proc.send_signal(sig)
        stdout, stderr = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == code, stderr
    assert "Traceback" not in stderr
    _wait_for(lambda: not any(_alive(w) for w in workers), "the workers to end", limit_s=10)
    printed = json.loads(stdout)
    assert printed["partial"] is True
    kept = json.loads((out / "campaign.json").read_text())
    assert kept["partial"] is True and kept["missions"] == printed["missions"]
    mission = kept["missions"][0]
    assert mission["trials_finished"] == kept["campaign"]["trials_run"] < 5000
    assert sum(mission["results"].values()) == mission["trials_finished"]
    assert "interrupted" not in mission["results"]  # a batch cut short is left out whole
    assert f"{kept['campaign']['trials_run']} finished trials kept" in stderr


def test_jobs_above_the_cpu_count_are_capped_with_a_note(capsys: pytest.CaptureFixture[str]) -> None:
    cpus = default_jobs()
    code = main(["campaign", str(COURSE_D), "--trials", "2", "--jobs", str(cpus + 3), "--json"])
    captured = capsys.readouterr()
    assert code == 0
    assert f"--jobs {cpus + 3} capped at {cpus}" in captured.err
    assert json.loads(captured.out)["campaign"]["executor"] == ("local:1" if cpus == 1 else f"local:{cpus}")
    code = main(["campaign", str(COURSE_D), "--trials", "2", "--jobs", str(cpus + 1), "--jobs-force", "--json"])
    captured = capsys.readouterr()
    assert code == 0 and "capped" not in captured.err
    assert json.loads(captured.out)["campaign"]["executor"] == f"local:{cpus + 1}"
    assert main(["campaign", str(COURSE_D), "--trials", "2", "--jobs", "100000", "--jobs-force"]) == 2
    assert "at most" in capsys.readouterr().err


def test_an_inline_campaign_interrupted_keeps_only_whole_trials(tmp_path: Path) -> None:
    if os.name != "posix":
        pytest.skip("signals")
    proc = subprocess.Popen(
        [sys.executable, "-m", "airo_mission.cli", "campaign", str(COURSE_D), "--trials", "5000", "--jobs", "1",
         "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
    )
    time.sleep(3.0)  # imports done, trials under way
    proc.send_signal(signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 143, stderr
    doc = json.loads(stdout)
    assert doc["partial"] is True
    assert "interrupted" not in doc["missions"][0]["results"]
