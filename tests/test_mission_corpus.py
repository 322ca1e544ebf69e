"""Golden error text for the corpus of broken files under tests/data/invalid/.

Each ``NAME.yaml`` has ``NAME.expected`` holding exactly the lines
``airo-mission validate NAME.yaml`` prints (run from that directory).
"""

from __future__ import annotations

import argparse
import io
import os
import re
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest

from airo_mission.commands import validate
from airo_mission.errors import MissionFileError
from airo_mission.mission.loader import load_mission

INVALID = Path(__file__).parent / "data" / "invalid"
CASES = sorted(p.stem for p in INVALID.glob("*.yaml"))
# The list of known names depends on which plugins are installed; the golden
# files keep only the "did you mean" part exact.
_KNOWN = re.compile(r"; known: [^\n]*")


def _golden(text: str) -> str:
    return _KNOWN.sub("; known: ...", text)


def run_validate(argv: list[str]) -> int:
    """The validate sub-command through its own parser (the full CLI is tested elsewhere)."""
    parser = argparse.ArgumentParser(prog="airo-mission")
    validate.register(parser.add_subparsers())
    args = parser.parse_args(["validate", *argv])
    return int(args.func(args))


def validate_in(folder: Path, name: str) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of ``validate NAME.yaml`` run in ``folder`` (paths print as in the goldens)."""
    out, err = io.StringIO(), io.StringIO()
    old = os.getcwd()
    os.chdir(folder)
    try:
        with redirect_stdout(out), redirect_stderr(err):
            code = run_validate([f"{name}.yaml"])
    finally:
        os.chdir(old)
    return code, out.getvalue(), err.getvalue()


def test_corpus_is_large_enough() -> None:
    assert len(CASES) >= 25
    assert all((INVALID / f"{c}.expected").is_file() for c in CASES)


@pytest.mark.parametrize("name", CASES)
def test_golden_errors(name: str) -> None:
    code, out, err = validate_in(INVALID, name)
    assert code == 2
    assert "Traceback" not in out + err
    expected = (INVALID / f"{name}.expected").read_text(encoding="utf-8")
    assert _golden(out) == _golden(expected)
    for line in out.splitlines():
        file, lineno, col, _rest = line.split(":", 3)
        assert file.endswith(".yaml")
        assert int(lineno) >= 0 and int(col) >= 0


@pytest.mark.parametrize("name", CASES)
def test_loader_raises_only_its_own_error(name: str) -> None:
    with pytest.raises(MissionFileError) as info:
        load_mission(INVALID / f"{name}.yaml")
    assert info.value.errors
    # The positions the loader reports are the ones validate prints.
    expected_lines = (INVALID / f"{name}.expected").read_text(encoding="utf-8").splitlines()
    got = [(e.line, e.column, e.path or "<root>") for e in info.value.errors]
    want = []
    for line in expected_lines:
        _file, lineno, col, rest = line.split(":", 3)
        want.append((int(lineno), int(col), rest.strip().split(": ", 1)[0]))
    assert got == want


def test_alias_bomb_fails_fast() -> None:
    bomb = INVALID / "alias-bomb.yaml"
    assert bomb.stat().st_size <= 1024
    with pytest.raises(MissionFileError) as info:
        load_mission(bomb)
    assert "aliases are not allowed" in info.value.errors[0].message
