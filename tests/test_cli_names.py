"""Mission names with newlines or ANSI escapes are printed escaped wherever the CLI prints them (issue 19)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from airo_mission.cli import main

EVIL = 'line1\\nFAKE: completed\\e[2J\\e[31mred\\u202e'  # YAML escapes: newline, ESC, RTL override


def _mission(tmp_path: Path) -> Path:
    path = tmp_path / "evil.yaml"
    path.write_text(f'version: 1\nname: "{EVIL}"\nsteps:\n  - straight: {{distance_m: 0.05}}\n', encoding="utf-8")
    return path


def _inert(text: str) -> None:
    assert "\x1b" not in text and "\u202e" not in text
    assert not any(line.startswith("FAKE") for line in text.splitlines())


def test_dry_run_summarize_and_campaign_print_the_name_escaped(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mission = _mission(tmp_path)
    out = tmp_path / "run"
    assert main(["dry-run", str(mission), "--out", str(out)]) == 0
    printed = capsys.readouterr()
    _inert(printed.out + printed.err)
    assert "line1\\nFAKE: completed\\x1b[2J" in printed.out
    # the data keeps the real name: only what goes to a terminal is escaped
    assert json.loads((out / "summary.json").read_text())["mission"].startswith("line1\nFAKE")
    assert main(["summarize", str(out)]) == 0
    printed = capsys.readouterr()
    _inert(printed.out + printed.err)
    assert main(["campaign", str(mission), "--trials", "1", "--jobs", "1"]) == 0
    printed = capsys.readouterr()
    _inert(printed.out + printed.err)
    assert "line1\\nFAKE" in printed.out


def test_an_error_message_quoting_a_name_stays_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mission = _mission(tmp_path)
    code = main(["campaign", str(mission), "--trials", "1", "--jobs", "1", "--set", "psi2_sigma_deg=11"])
    err = capsys.readouterr().err
    assert code == 2
    _inert(err)
    assert len(err.strip().splitlines()) == 1 and "line1\\nFAKE" in err
