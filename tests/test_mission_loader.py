"""The mission loader: examples load, safety caps, positions, and its only error type."""

from __future__ import annotations

import hashlib
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from airo_mission.errors import MissionFileError
from airo_mission.mission import safe_yaml
from airo_mission.mission.loader import (
    builtin_courses,
    check_file,
    load_mission,
    load_mission_text,
    load_pipe,
)
from airo_mission.mission.model import TBranchParams, step_params

REPO = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((REPO / "missions").glob("*.yaml"))


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.name)
def test_every_example_loads(path: Path) -> None:
    loaded = load_mission(path)
    assert loaded.path == str(path)
    assert loaded.sha256 == hashlib.sha256(path.read_bytes()).hexdigest()
    assert loaded.pipe is not None
    assert loaded.robot.name == "airo-5.2"
    assert path.read_text(encoding="utf-8").startswith(
        "# yaml-language-server: $schema=../schema/mission.schema.json\n"
    )


@pytest.mark.parametrize("letter", "ABCDEFGHIJ")
def test_course_missions_use_the_papers_settings(letter: str) -> None:
    loaded = load_mission(REPO / "missions" / f"course-{letter}.yaml")
    m = loaded.mission
    assert m.pipe == f"courses/{letter}"
    assert m.backend.name == "sim"
    assert m.control.torque_nm == -1.0
    tb = [step_params(s) for s in m.steps if isinstance(step_params(s), TBranchParams)]
    assert len(tb) == 1
    t = tb[0]
    assert (t.trajectory.alpha_deg, t.trajectory.beta_deg) == (35, 15)
    assert t.trajectory.omega_rad_s == (1.2 if letter in "GH" else 1.6)
    assert t.detector == {"moving_average": {"threshold_deg": 1.0, "min_samples": 10}}
    assert (t.retry.attempts, t.retry.backoff_m) == (5, 0.25)
    assert loaded.pipe is not None
    tee = loaded.pipe.segments[1].tee  # type: ignore[union-attr]
    assert t.exit == tee.exit


def test_builtin_courses_all_load() -> None:
    names = builtin_courses()
    assert names == [f"courses/{c}" for c in "ABCDEFGHIJ"]
    for name in names:
        pipe = load_pipe(name)
        assert pipe.name == f"course-{name[-1]}"


def test_pipe_errors_point_into_the_pipe_file(tmp_path: Path) -> None:
    (tmp_path / "p.yaml").write_text(
        "version: 1\nname: p\ninner_diameter_m: 0.104\nsegments:\n  - straight: {length_m: -1}\n"
    )
    with pytest.raises(MissionFileError) as info:
        load_pipe("p.yaml", tmp_path)
    (err,) = info.value.errors
    assert (err.file, err.line, err.column, err.path) == (
        str(tmp_path / "p.yaml"), 5, 26, "segments.0.straight.length_m"
    )


def test_every_error_at_once_with_positions() -> None:
    text = (
        "version: 2\n"
        "name: x\n"
        "control: {speed_mps: 0.5}\n"
        "steps:\n"
        "  - straight: {distance_m: 0}\n"
        "  - tbranch: {exit: sideways}\n"
    )
    with pytest.raises(MissionFileError) as info:
        load_mission_text(text, "m.yaml")
    got = [(e.line, e.column, e.path) for e in info.value.errors]
    assert got == [
        (1, 10, "version"),
        (3, 22, "control.speed_mps"),
        (5, 28, "steps.0.straight.distance_m"),
        (6, 21, "steps.1.tbranch.exit"),
    ]


def test_return_alias_shown_as_return() -> None:
    text = "version: 1\nname: x\nsteps:\n  - return: {distance_m: -2}\n"
    with pytest.raises(MissionFileError) as info:
        load_mission_text(text, "m.yaml")
    assert [e.path for e in info.value.errors] == ["steps.0.return.distance_m"]


def test_size_cap(tmp_path: Path) -> None:
    big = tmp_path / "big.yaml"
    big.write_text("version: 1\nname: x\ndescription: '" + "a" * (1 << 20) + "'\n")
    (err,) = check_file(big)
    assert "larger than" in err.message


def test_node_cap() -> None:
    text = "version: 1\nname: x\nsteps: [" + ", ".join(["1"] * (safe_yaml.MAX_NODES + 5)) + "]\n"
    with pytest.raises(MissionFileError) as info:
        load_mission_text(text)
    assert "values" in info.value.errors[0].message


def test_explicit_core_tags_are_allowed() -> None:
    text = (
        "version: !!int 1\nname: !!str 012\nsteps:\n  - inspect: {label: !!str yes, dwell_s: 1}\n"
    )
    loaded = load_mission_text(text)
    assert loaded.mission.name == "012"
    assert step_params(loaded.mission.steps[0]).label == "yes"


def test_quoted_values_are_text() -> None:
    loaded = load_mission_text("version: 1\nname: 'no'\nsteps:\n  - inspect: {label: '1:30'}\n")
    assert loaded.mission.name == "no"


# ---------------------------------------------------------------- properties

_SETTINGS = settings(max_examples=150, deadline=None,
                     suppress_health_check=[HealthCheck.too_slow])

_keys = st.sampled_from(
    ["version", "name", "steps", "straight", "tbranch", "bend", "return", "inspect", "exit",
     "distance_m", "pipe", "robot", "backend", "sim", "detector", "moving_average", "to",
     "robot_overrides", "control", "safety", "speed_mps", "x"]
) | st.text(max_size=8)
_scalars = (
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=True)
    | st.text(max_size=12) | st.sampled_from(["courses/A", "courses/Z", "pipes/x.yaml", "entry",
                                               "main", "branch", "sim"])
)
_data = st.recursive(
    _scalars,
    lambda children: st.lists(children, max_size=4) | st.dictionaries(_keys, children, max_size=5),
    max_leaves=25,
)


@_SETTINGS
@given(st.text(max_size=300))
def test_arbitrary_text_only_raises_mission_file_error(text: str) -> None:
    try:
        load_mission_text(text, "fuzz.yaml")
    except MissionFileError as exc:
        assert exc.errors
        for e in exc.errors:
            assert e.line >= 0 and e.column >= 0


_FRAGMENTS = st.sampled_from([
    "version: 1\n", "name: x\n", "steps:\n", "  - ", "straight: ", "{distance_m: 0.2}",
    "tbranch: {exit: branch}", "pipe: courses/D\n", "pipe: pipes/survey.yaml\n", "&a ", "*a",
    "!!python/object:os.system ", "!!binary ", "!custom ", "\t", "[", "]", "{", "}", ": ", ", ",
    "\n", "---\n", "...\n", "'", '"', "no", "012", "1:30", "1e3", ".nan", "? ", "<<: ", "|\n",
    "  ", "- ", "#", "%YAML 1.1\n", "\ufeff", "\x85", "\x07", "~", "2024-01-01",
])


@_SETTINGS
@given(st.lists(_FRAGMENTS, max_size=40).map("".join))
def test_yaml_like_text_only_raises_mission_file_error(text: str) -> None:
    try:
        load_mission_text(text, "fuzz.yaml", REPO / "missions")
    except MissionFileError as exc:
        assert exc.errors


@_SETTINGS
@given(_data)
def test_arbitrary_mappings_only_raise_mission_file_error(data: object) -> None:
    doc = {"version": 1, "name": "fuzz", "steps": data} if not isinstance(data, dict) else data
    text = yaml.safe_dump(doc, allow_unicode=True)
    try:
        load_mission_text(text, "fuzz.yaml", REPO / "missions")
    except MissionFileError as exc:
        assert exc.errors


@_SETTINGS
@given(st.dictionaries(_keys, _data, max_size=6))
def test_arbitrary_step_mappings_only_raise_mission_file_error(step: dict[str, object]) -> None:
    doc = {"version": 1, "name": "fuzz", "pipe": "courses/D", "steps": [step]}
    try:
        load_mission_text(yaml.safe_dump(doc), "fuzz.yaml")
    except MissionFileError as exc:
        assert exc.errors
