"""A CAN backend that cannot work is a configuration error: exit 2 and no run directory (issue 16)."""

from __future__ import annotations

from pathlib import Path

import pytest

from airo_mission.cli import main

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def no_can_config(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    for name in ("CAN_INTERFACE", "CAN_CHANNEL", "CAN_BITRATE", "CAN_CONFIG"):
        monkeypatch.delenv(name, raising=False)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))  # no ~/can.conf
    if Path("/etc/can.conf").exists():
        pytest.skip("/etc/can.conf configures python-can on this machine")


@pytest.mark.parametrize(
    ("env", "message"),
    [({}, "no CAN interface configured"), ({"CAN_INTERFACE": "bogus"}, 'Unknown interface type "bogus"')],
)
def test_run_on_can_without_a_usable_interface_is_exit_2_without_a_run_directory(
    no_can_config: None, monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str],
    env: dict[str, str], message: str,
) -> None:
    for k, v in env.items():
        monkeypatch.setenv(k, v)
    out = tmp_path / "run"
    assert main(["run", str(ROOT / "missions" / "course-A.yaml"), "--backend", "can", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "CAN_INTERFACE" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()
