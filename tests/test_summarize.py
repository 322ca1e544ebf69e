"""``airo-mission summarize``: summary.json rebuilt from a run directory equals the runner's own.

Every run ending (completed, aborted after exhausted retries, aborted with a
return, faulted, interrupted) is run for real on the simulator; its
summary.json is deleted and rebuilt, and must match field for field except
the values only the live process knew. Crash remnants (partial last lines,
no summary) are rebuilt as ``interrupted`` with exit 137.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from mission_templates import COURSE_D

from airo_mission.cli import main
from airo_mission.engine.session import execute
from airo_mission.engine.signals import StopRequest
from airo_mission.exit_codes import ExitCode
from airo_mission.mission.loader import load_mission, load_mission_text
from airo_mission.telemetry.rebuild import rebuild_summary

MISSIONS = Path(__file__).resolve().parent.parent / "missions"


#: Only the live process knows these; the rebuild carries them over from an old summary or says None.
LIVE_ONLY = {"wall_time_s", "backend", "overruns", "rebuilt", "rebuilt_after_crash", "dropped_lines"}


def _course_d(**kw: Any) -> str:
    args = {"name": "d", "sim": "{seed: 4}", "threshold": 1.0, "attempts": 5, "on_abort": "stop"} | kw
    return COURSE_D.format(**args)


class _StopAfter(StopRequest):
    """A stop request that asks after ``n`` polls, as a SIGTERM arriving mid-run would."""

    def __init__(self, n: int, signum: int) -> None:
        super().__init__()
        self._n, self._sig = n, signum

    @property
    def requested(self) -> bool:
        self._n -= 1
        if self._n <= 0 and self.signum is None:
            self.signum = self._sig
        return self.signum is not None


def _run(tmp_path: Path, text: str, **kw: Any) -> tuple[Path, dict[str, Any]]:
    loaded = load_mission_text(text, str(tmp_path / "m.yaml"))
    out = tmp_path / "run"
    result = execute(loaded, out_dir=out, **kw)
    return out, result.summary


def _assert_same(live: dict[str, Any], rebuilt: dict[str, Any]) -> None:
    for key, value in live.items():
        if key in LIVE_ONLY:
            continue
        assert rebuilt.get(key) == value, f"{key}: live {value!r} != rebuilt {rebuilt.get(key)!r}"


SIM_FAULT = "{seed: 2, faults: [{kind: torque_spike, at_s: 2.0}]}"
SIM_SHORT_LOSS = "{seed: 4, faults: [{kind: comm_loss, at_s: 2.0, duration_s: 0.1}]}"
SIM_LONG_LOSS = "{seed: 2, faults: [{kind: comm_loss, at_s: 2.0, duration_s: 1.0}]}"


@pytest.mark.parametrize(
    ("text", "kw", "result"),
    [
        pytest.param((MISSIONS / "course-A.yaml").read_text(), {}, "completed", id="completed"),
        pytest.param(_course_d(threshold=5.0, attempts=3), {}, "aborted", id="retries-exhausted"),
        pytest.param(_course_d(threshold=5.0, attempts=2, on_abort="return"), {}, "aborted", id="abort-return"),
        pytest.param(_course_d(sim=SIM_FAULT), {}, "faulted", id="faulted"),
        pytest.param(_course_d(sim=SIM_SHORT_LOSS), {}, "completed", id="frameless-ticks"),
        pytest.param(_course_d(sim=SIM_LONG_LOSS), {}, "faulted", id="stale"),
        pytest.param(_course_d(), {"stop": _StopAfter(150, 15)}, "interrupted", id="sigterm"),
        pytest.param(_course_d(), {"stop": _StopAfter(40, 2)}, "interrupted", id="sigint"),
    ],
)
def test_rebuilt_summary_equals_the_runners(tmp_path: Path, text: str, kw: dict[str, Any], result: str) -> None:
    out, live = _run(tmp_path, text, **kw)
    assert live["result"] == result
    (out / "summary.json").unlink()
    rebuilt = rebuild_summary(out)
    _assert_same(live, rebuilt)
    assert rebuilt["rebuilt"] is True and rebuilt["rebuilt_after_crash"] is False
    assert rebuilt["wall_time_s"] is None


def test_old_summary_values_are_carried_over(tmp_path: Path) -> None:
    loaded = load_mission(MISSIONS / "course-B.yaml")
    live = execute(loaded, out_dir=tmp_path / "run").summary
    assert main(["summarize", str(tmp_path / "run")]) == 0
    rebuilt = json.loads((tmp_path / "run" / "summary.json").read_text())
    _assert_same(live, rebuilt)
    assert rebuilt["wall_time_s"] == live["wall_time_s"] and rebuilt["backend"] == live["backend"]


def test_a_killed_run_is_rebuilt_from_what_was_flushed(tmp_path: Path) -> None:
    """Cut the files as a SIGKILL mid-write would: a partial row and a partial event line."""
    out, live = _run(tmp_path, (MISSIONS / "course-A.yaml").read_text())
    (out / "summary.json").unlink()
    telemetry = (out / "telemetry.csv").read_text().splitlines(keepends=True)
    keep_rows = 230  # header + 229 rows: inside the T-branch step
    cut = "".join(telemetry[: keep_rows + 1]) + telemetry[keep_rows + 1][:17]
    (out / "telemetry.csv").write_text(cut)
    last_t = float(telemetry[keep_rows].split(",")[0])
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    kept = [e for e in events if e["t_s"] <= last_t]
    text = "".join(json.dumps(e) + "\n" for e in kept) + '{"event": "transi'
    (out / "events.jsonl").write_text(text)
    doc = rebuild_summary(out)
    assert doc["result"] == "interrupted" and doc["exit_code"] == ExitCode.KILLED
    assert doc["rebuilt_after_crash"] is True and doc["dropped_lines"] == 2
    assert doc["ticks"] == keep_rows
    assert doc["sim_time_s"] == pytest.approx(last_t - 0.05)
    steps = doc["steps"]
    assert steps[0] == {k: v for k, v in live["steps"][0].items()}  # finished before the kill
    assert steps[1]["result"] == "interrupted" and steps[2]["result"] == "not_reached"
    assert steps[1]["detections"] == live["steps"][1]["detections"]


def test_summarize_cli_json_and_bad_directories(tmp_path: Path) -> None:
    out, live = _run(tmp_path, _course_d(sim=SIM_FAULT))
    (out / "summary.json").unlink()
    proc = subprocess.run(
        [sys.executable, "-m", "airo_mission.cli", "summarize", str(out), "--json"],
        capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["result"] == "faulted" and doc == json.loads((out / "summary.json").read_text())
    for bad in (tmp_path / "missing", tmp_path / "m.yaml"):
        proc = subprocess.run(
            [sys.executable, "-m", "airo_mission.cli", "summarize", str(bad)],
            capture_output=True, text=True, timeout=60,
        )
        assert proc.returncode == 2 and "Traceback" not in proc.stderr and "error" in proc.stderr
    (tmp_path / "empty").mkdir()
    (tmp_path / "empty" / "telemetry.csv").write_text("not,a,telemetry,header\n")
    assert main(["summarize", str(tmp_path / "empty")]) == 2


@pytest.mark.parametrize("stop_after", [60, 250], ids=["stopped-in-straight", "stopped-after-detection"])
def test_a_resumed_run_is_rebuilt_as_the_runner_summarises_it(tmp_path: Path, stop_after: int) -> None:
    """Stop, resume into the same directory (events and rows appended), then rebuild."""
    loaded = load_mission(MISSIONS / "course-A.yaml")
    out = tmp_path / "run"
    first = execute(loaded, out_dir=out, stop=_StopAfter(stop_after, 2))
    assert first.result == "interrupted"
    live = execute(loaded, resume=out).summary
    assert live["result"] == "completed"
    (out / "summary.json").unlink()
    rebuilt = rebuild_summary(out)
    _assert_same({k: v for k, v in live.items() if k != "resumes"}, rebuilt)
