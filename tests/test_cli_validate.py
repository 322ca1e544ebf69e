"""``airo-mission validate`` and ``airo-mission schema`` through the real command line."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
INVALID = REPO / "tests" / "data" / "invalid"


def _cli(*args: str, cwd: Path = REPO) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "airo_mission.cli", *args],
        cwd=cwd, capture_output=True, text=True, timeout=120,
    )


def _examples() -> list[str]:
    files = sorted(str(p.relative_to(REPO)) for p in (REPO / "missions").glob("*.yaml"))
    files += sorted(str(p.relative_to(REPO)) for p in (REPO / "missions").glob("*/*.yaml"))
    return files


def test_examples_validate_with_exit_0() -> None:
    files = _examples()
    assert len(files) >= 14
    proc = _cli("validate", *files)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stdout == ""
    assert "Traceback" not in proc.stderr
    assert proc.stderr.count(": ok") == len(files)


def test_bad_input_exit_2_and_json_shape() -> None:
    names = ["syntax-error.yaml", "binary.yaml", "empty.yaml", "missing.yaml", ".",
             "broken-pipe-file.yaml", "pipes/broken.yaml"]
    proc = _cli("validate", "--json", *names, cwd=INVALID)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    doc = json.loads(proc.stdout)
    paths = [f["path"] for f in doc["files"]]
    assert paths == names  # the pipe file's errors are listed once, under its own name
    by_path = {f["path"]: f for f in doc["files"]}
    for name in names:
        entry = by_path[name]
        assert entry["valid"] is False
        assert entry["errors"], name
        for err in entry["errors"]:
            assert set(err) == {"line", "column", "path", "message"}
    assert by_path["missing.yaml"]["errors"][0]["message"] == "file not found"
    assert "directory" in by_path["."]["errors"][0]["message"]
    assert len(by_path["pipes/broken.yaml"]["errors"]) == 2


def test_mixed_valid_and_invalid_text_output() -> None:
    proc = _cli("validate", "missions/course-A.yaml", "tests/data/invalid/wrong-exit.yaml")
    assert proc.returncode == 2
    assert proc.stdout.startswith("tests/data/invalid/wrong-exit.yaml:8:21: steps.1.tbranch.exit:")
    assert "missions/course-A.yaml: ok" in proc.stderr


def test_schema_command_matches_checked_in_copy(tmp_path: Path) -> None:
    # without plugins: exactly the checked-in copy (with them: tests/test_schema_models.py)
    proc = _cli("schema", "--no-plugins")
    assert proc.returncode == 0
    assert proc.stdout == (REPO / "schema" / "mission.schema.json").read_text(encoding="utf-8")
    out = tmp_path / "s.json"
    assert _cli("schema", "--pipe", "-o", str(out)).returncode == 0
    assert out.read_text(encoding="utf-8") == (REPO / "schema" / "pipe.schema.json").read_text(
        encoding="utf-8"
    )


@pytest.mark.parametrize("target", ["/nonexistent-dir/s.json", "."])
def test_schema_cannot_write(target: str) -> None:
    proc = _cli("schema", "-o", target)
    assert proc.returncode == 2
    assert "cannot write" in proc.stderr
    assert "Traceback" not in proc.stderr
