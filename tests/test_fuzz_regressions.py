"""Every kept fuzz input (tests/data/fuzz/<target>/) replayed through its target, without atheris.

The targets are the same functions atheris fuzzes (fuzz/fuzz_*.py); a crash
the fuzzer finds is saved in the target's directory and stays a test here.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from types import ModuleType

import pytest

FUZZ_DIR = Path(__file__).resolve().parent.parent / "fuzz"
TARGETS = {
    "mission": "fuzz_mission",
    "pipe": "fuzz_pipe",
    "can_frame": "fuzz_can_frame",
    "replay_log": "fuzz_replay_log",
    "cli_values": "fuzz_cli_values",
    "run_dir": "fuzz_run_dir",
}


def _target(module: str) -> ModuleType:
    if str(FUZZ_DIR) not in sys.path:
        sys.path.insert(0, str(FUZZ_DIR))
    return importlib.import_module(module)


def _cases() -> list[tuple[str, Path]]:
    harness = _target("_harness")
    return [(name, path) for name in TARGETS for path in harness.corpus_files(name)]


def test_every_target_has_regression_files() -> None:
    names = {name for name, _ in _cases()}
    assert names == set(TARGETS)


@pytest.mark.parametrize(("name", "path"), _cases(), ids=lambda v: v.name if isinstance(v, Path) else v)
def test_kept_input_does_not_crash(name: str, path: Path) -> None:
    _target(TARGETS[name]).test_one_input(path.read_bytes())


@pytest.mark.parametrize("name", sorted(TARGETS))
def test_targets_run_as_scripts_without_atheris_as_a_corpus_replay(name: str, tmp_path: Path) -> None:
    """``python fuzz/fuzz_X.py FILE`` replays when atheris is absent (simulated by hiding it)."""
    import subprocess

    hide = tmp_path / "atheris.py"
    hide.write_text("raise ImportError('hidden for this test')\n")
    harness = _target("_harness")
    files = [str(p) for p in harness.corpus_files(name)][:3]
    proc = subprocess.run(
        [sys.executable, str(FUZZ_DIR / f"{TARGETS[name]}.py"), *files],
        capture_output=True, text=True, timeout=120,
        env={"PYTHONPATH": str(tmp_path), "PATH": "/usr/bin:/bin"},
    )
    assert proc.returncode == 0, proc.stderr
    assert f"replayed {len(files)} file(s)" in proc.stderr
