"""Every constant of the default profile carries its provenance (issue 28, item 1).

Which bug makes this fail: a RobotParams field added without saying where
its value comes from, an unknown whose default lies outside its declared
range, or an unknown described as such in one place and not the other.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from airo_mission.backends.sim.firmware import FirmwareGains, JointFirmware
from airo_mission.robot.params import RobotParams
from airo_mission.robot.provenance import (
    COURSE_INPUT_DEFAULTS,
    COURSE_INPUTS,
    PROVENANCE,
    Provenance,
    unknowns,
)

DOC = Path(__file__).resolve().parent.parent / "docs" / "simulator.md"


def test_every_robot_field_has_a_provenance() -> None:
    fields = set(RobotParams.model_fields) - {"name"}
    assert fields == set(PROVENANCE)


@pytest.mark.parametrize("name", sorted(unknowns()))
def test_unknowns_default_inside_their_range_and_documented(name: str) -> None:
    prov = unknowns()[name]
    assert prov.low is not None and prov.high is not None
    default = COURSE_INPUT_DEFAULTS[name] if name in COURSE_INPUT_DEFAULTS else float(RobotParams.model_fields[name].default)
    assert prov.low <= default <= prov.high
    assert f"`{name}`" in DOC.read_text(encoding="utf-8")


def test_robot_fields_marked_unknown_say_so_in_their_description() -> None:
    for name, prov in PROVENANCE.items():
        description = RobotParams.model_fields[name].description or ""
        if prov.kind == "unknown" and name.startswith(("firmware_", "turn_", "release_", "gravity_")):
            assert description.startswith(f"unknown, range [{prov.low:g}, {prov.high:g}]"), name


def test_a_provenance_is_checked() -> None:
    with pytest.raises(ValueError):
        Provenance("unknown", "no range")
    with pytest.raises(ValueError):
        Provenance("paper", "a range", 0.0, 1.0)
    assert Provenance("unknown", "x", 1.0, 2.0).text().startswith("unknown: range [1, 2]")


def test_firmware_gains_come_from_the_profile() -> None:
    assert JointFirmware(RobotParams(), 0.0).gains == FirmwareGains()
    faster = RobotParams(firmware_angle_kp=12.0)
    assert JointFirmware(faster, 0.0).gains.angle_kp == 12.0


def test_the_documented_table_is_the_provenance_table() -> None:
    """docs/simulator.md's table row of each constant says what robot/provenance.py says (no stale row)."""
    doc = DOC.read_text(encoding="utf-8")
    for name, prov in {**PROVENANCE, **COURSE_INPUTS}.items():
        rows = [line for line in doc.splitlines() if line.startswith(f"| `{name}` |")]
        assert len(rows) == 1, name
        assert rows[0].rstrip().endswith(f"| {prov.text()} |"), name
