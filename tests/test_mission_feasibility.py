"""Feasibility: the documented path-length conventions and the step cursor rules."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from airo_mission.errors import MissionFileError
from airo_mission.mission.feasibility import describe_feature, pipe_features
from airo_mission.mission.loader import load_mission_text
from airo_mission.mission.pipe import PipeNetwork

PIPE = """version: 1
name: t
inner_diameter_m: 0.104
segments:
  - straight: {length_m: 0.5}
  - straight: {length_m: 0.3, inclination_deg: 30}
  - bend: {angle_deg: 90, radius_m: 0.2, plane_deg: 90}
  - straight: {length_m: 0.4}
  - tee: {entry: branch, exit: main}
  - straight: {length_m: 0.5}
"""


@pytest.fixture
def pipe_dir(tmp_path: Path) -> Path:
    (tmp_path / "p.yaml").write_text(PIPE)
    return tmp_path


def _errors(pipe_dir: Path, steps: str) -> list[tuple[str, str]]:
    text = f"version: 1\nname: x\npipe: p.yaml\nsteps:\n{steps}"
    try:
        load_mission_text(text, "m.yaml", pipe_dir)
    except MissionFileError as exc:
        return [(e.path, e.message) for e in exc.errors]
    return []


def test_path_lengths_follow_the_conventions() -> None:
    import yaml

    pipe = PipeNetwork.model_validate(yaml.safe_load(PIPE))
    f = pipe_features(pipe)
    assert [x.kind for x in f] == ["straight", "straight", "bend", "straight", "tee", "straight"]
    assert f[2].length_m == pytest.approx(0.2 * math.pi / 2)  # radius · angle
    assert f[4].length_m == pytest.approx(0.104)  # a tee: the inner diameter
    assert f[0].start_m == 0.0 and f[1].start_m == pytest.approx(0.5)
    assert describe_feature(f[4]) == "segment 4 (tee, entry branch → exit main)"


def test_a_feasible_route(pipe_dir: Path) -> None:
    steps = (
        "  - straight: {distance_m: 0.85}\n"  # joins segments 0 and 1, within 0.1 m
        "  - bend: {angle_deg: 90.5, plane_deg: 95}\n"
        "  - straight: {distance_m: 0.2}\n"
        "  - tbranch: {exit: main, search_m: 0.3}\n"
        "  - inspect: {label: here}\n"
        "  - straight: {distance_m: 0.3}\n"
        "  - return: {distance_m: 0.2}\n"
        "  - return: {to: entry}\n"
    )
    assert _errors(pipe_dir, steps) == []


def test_straight_into_a_bend(pipe_dir: Path) -> None:
    got = _errors(pipe_dir, "  - straight: {distance_m: 0.95}\n")
    assert got[0][0] == "steps.0.straight.distance_m"
    assert "segment 2 (bend, 90° in plane 90°)" in got[0][1]


def test_bend_checks_angle_and_plane(pipe_dir: Path) -> None:
    got = _errors(pipe_dir, "  - straight: {distance_m: 0.8}\n  - bend: {angle_deg: 45}\n")
    assert sorted(p for p, _m in got) == ["steps.1.bend.angle_deg", "steps.1.bend.plane_deg"]


def test_tbranch_where_a_bend_is(pipe_dir: Path) -> None:
    got = _errors(pipe_dir, "  - straight: {distance_m: 0.8}\n  - tbranch: {exit: main}\n")
    assert got == [("steps.1.tbranch", "a tbranch step needs a tee ahead, but the next feature "
                    "(the head is 0.80 m from the entry) is segment 2 (bend, 90° in plane 90°)")]


def test_checking_stops_after_a_plugin_step(pipe_dir: Path) -> None:
    # An unknown plugin step is reported; the steps after it are not followed.
    got = _errors(pipe_dir, "  - crawl: {}\n  - tbranch: {exit: branch}\n")
    assert [p for p, _m in got] == ["steps.0.crawl"]


def test_return_beyond_the_entry(pipe_dir: Path) -> None:
    got = _errors(pipe_dir, "  - straight: {distance_m: 0.3}\n  - return: {distance_m: 0.5}\n")
    assert got[0][0] == "steps.1.return.distance_m"
    assert "0.30 m travelled" in got[0][1]


def test_bend_too_far_ahead(pipe_dir: Path) -> None:
    got = _errors(pipe_dir, "  - straight: {distance_m: 0.5}\n  - bend: {angle_deg: 90, plane_deg: 90}\n")
    assert got == [("steps.1.bend", "segment 2 (bend, 90° in plane 90°) starts 0.30 m ahead (the "
                    "head is 0.50 m from the entry); a bend step drives only through the bend "
                    "itself: drive to it with a straight step first")]
