"""The example plugin package: installed into the running venv, found by entry point, dry-run by the CLI.

``plugins/airo-detector-example`` is its own distribution. If it is not
importable yet, it is installed editable (``pip install -e ... --no-deps``)
in a subprocess; only if that is impossible (no pip, no build backend) the
test is skipped, with pip's own message as the reason. The mission under the
plugin is then dry-run through the real ``airo-mission`` command in a fresh
process (entry points are read at start-up) and its detection records must
name the plugin's detector.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PLUGIN = REPO / "plugins" / "airo-detector-example"
MISSION = PLUGIN / "missions" / "course-A-consecutive.yaml"


def _installed() -> bool:
    probe = subprocess.run(
        [sys.executable, "-c", "import airo_detector_example"], capture_output=True, text=True, timeout=60
    )
    return probe.returncode == 0


@pytest.fixture(scope="module")
def plugin() -> None:
    if importlib.util.find_spec("airo_detector_example") is not None and _installed():
        return
    errors = []
    for extra in ([], ["--no-build-isolation"]):
        proc = subprocess.run(
            [sys.executable, "-m", "pip", "install", "-q", "--no-deps", *extra, "-e", str(PLUGIN)],
            capture_output=True,
            text=True,
            timeout=300,
        )
        if proc.returncode == 0 and _installed():
            return
        errors.append(proc.stderr.strip().splitlines()[-1:] or ["no output"])
    pytest.skip(f"cannot install the example plugin into this environment: {errors}")


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "airo_mission.cli", *args], capture_output=True, text=True, timeout=120
    )


def test_plugin_mission_validates(plugin: None) -> None:
    proc = _cli("validate", str(MISSION))
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_plugin_mission_dry_runs_with_the_plugin_detector(plugin: None, tmp_path: Path) -> None:
    proc = _cli("dry-run", str(MISSION), "--seed", "3", "--out", str(tmp_path / "run"), "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    assert summary["result"] == "completed"
    tbranch = next(s for s in summary["steps"] if s["kind"] == "tbranch")
    assert tbranch["detections"], "the plugin's detector never triggered"
    assert {d["detector"] for d in tbranch["detections"]} == {"consecutive"}
    events = [json.loads(line) for line in (tmp_path / "run" / "events.jsonl").read_text().splitlines()]
    armed = [e for e in events if e.get("event") == "detector_armed" or e.get("kind") == "detector_armed"]
    assert armed and all(e.get("detector") == "consecutive" for e in armed), armed[:1]
    assert any(e.get("detector") == "consecutive" for e in events if "detection" in json.dumps(e))


def test_a_misspelt_plugin_detector_gets_a_suggestion(plugin: None, tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(MISSION.read_text().replace("{consecutive:", "{consecutiv:"), encoding="utf-8")
    proc = _cli("validate", str(bad))
    assert proc.returncode == 2
    assert "did you mean 'consecutive'" in proc.stdout + proc.stderr
