"""Strictness (issue 19): explicit tags, no version coercion, a replay log confined like ``pipe:``."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from airo_mission.errors import MissionFileError
from airo_mission.mission.loader import check_file, load_mission, load_mission_text, load_pipe
from airo_mission.mission.model import ReplayOptions

INSPECT = "version: 1\nname: t\nsteps:\n  - inspect: {{label: valve, dwell_s: {value}}}\n"


@pytest.mark.parametrize(("value", "kind"), [
    ("!!int 012", "octal number 10"),
    ("!!int 1:20", "base-60 number 80"),
    ("!!float 0:1.6", "base-60 number 1.6"),
    ("!!int 0x1F", "hexadecimal number 31"),
    ("!!int 0b11", "binary number 3"),
    ("!!float 1_0.5", "number 10.5"),
    ("0x1F", "hexadecimal number 31"),
    ("1_000", "number 1000"),
])
def test_a_non_decimal_number_is_an_error_with_or_without_a_tag(value: str, kind: str) -> None:
    with pytest.raises(MissionFileError) as info:
        load_mission_text(INSPECT.format(value=value), "m.yaml")
    (err,) = info.value.errors
    assert (err.line, err.column, err.path) == (4, 38, "steps.0.inspect.dwell_s")
    assert kind in err.message
    if value.startswith("!!"):
        assert "without the tag" in err.message


@pytest.mark.parametrize("value", ["!!bool yes", "!!bool off", "!!null nothing"])
def test_explicit_bool_and_null_take_only_their_own_words(value: str) -> None:
    with pytest.raises(MissionFileError) as info:
        load_mission_text(INSPECT.format(value=value), "m.yaml")
    (err,) = info.value.errors
    assert err.path == "steps.0.inspect.dwell_s" and value.split()[0] in err.message


@pytest.mark.parametrize(("value", "dwell_s"), [("!!int 12", 12), ("!!float 1", 1.0), ("12", 12),
                                                ("1.0e+3", 1000.0)])
def test_plain_decimal_numbers_pass_tagged_or_not(value: str, dwell_s: float) -> None:
    step = load_mission_text(INSPECT.format(value=value), "m.yaml").mission.steps[0]
    assert step.inspect.dwell_s == dwell_s  # type: ignore[union-attr]


def test_an_explicit_str_tag_keeps_text() -> None:
    text = "version: 1\nname: !!str 012\nsteps:\n  - inspect: {label: !!str 1:20}\n"
    m = load_mission_text(text, "m.yaml").mission
    assert m.name == "012" and m.steps[0].inspect.label == "1:20"  # type: ignore[union-attr]


SEED = "version: 1\nname: t\nbackend:\n  sim: {{seed: {value}}}\nsteps:\n  - straight: {{distance_m: 0.1}}\n"


@settings(max_examples=60, deadline=None)
@given(st.integers(min_value=8, max_value=10**9), st.booleans())
def test_decimal_passes_and_octal_fails_whatever_the_tag(n: int, tagged: bool) -> None:
    tag = "!!int " if tagged else ""
    options = load_mission_text(SEED.format(value=f"{tag}{n}"), "m.yaml").mission.backend.options
    assert options.seed == n
    with pytest.raises(MissionFileError) as info:
        load_mission_text(SEED.format(value=f"{tag}0{n:o}"), "m.yaml")
    (err,) = info.value.errors
    assert err.path == "backend.sim.seed" and f"octal number {n}" in err.message


@pytest.mark.parametrize(("version", "words"), [
    ("true", "got true"), ("1.0", "got 1.0"), ("'1'", "not text"), ("2", "versions that exist: 1"),
    ("!!int 2", "versions that exist: 1"),
])
def test_version_is_exactly_the_number_1(version: str, words: str) -> None:
    with pytest.raises(MissionFileError) as info:
        load_mission_text(f"version: {version}\nname: t\nsteps:\n  - straight: {{distance_m: 0.1}}\n", "m.yaml")
    (err,) = info.value.errors
    assert (err.line, err.path) == (1, "version") and words in err.message
    assert "quotes for text" not in err.message  # quoting never helps


def test_a_pipe_file_version_is_not_coerced_either(tmp_path: Path) -> None:
    (tmp_path / "p.yaml").write_text("version: true\nname: p\ninner_diameter_m: 0.104\n"
                                     "segments:\n  - straight: {length_m: 1.0}\n")
    with pytest.raises(MissionFileError) as info:
        load_pipe("p.yaml", tmp_path)
    assert [e.path for e in info.value.errors] == ["version"]


# ------------------------------------------------------------------ replay log_path


def _replay_mission(folder: Path, log_path: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    mission = folder / "m.yaml"
    mission.write_text(f"version: 1\nname: r\nbackend:\n  replay: {{log_path: '{log_path}'}}\n"
                       "steps:\n  - straight: {distance_m: 0.1}\n")
    return mission


@pytest.mark.parametrize("log_path", ["../outside.blf", "/etc/passwd", "logs/../../outside.blf"])
def test_a_replay_log_outside_the_mission_folder_is_refused(tmp_path: Path, log_path: str) -> None:
    (tmp_path / "outside.blf").write_bytes(b"x")
    mission = _replay_mission(tmp_path / "mission", log_path)
    (err,) = check_file(mission)
    assert (err.line, err.column, err.path) == (4, 22, "backend.replay.log_path")
    assert err.message.startswith("replay frame log must be inside the mission's folder")


def test_a_symlink_out_of_the_mission_folder_is_refused(tmp_path: Path) -> None:
    (tmp_path / "secret.blf").write_bytes(b"x")
    folder = tmp_path / "mission"
    folder.mkdir()
    (folder / "frames.blf").symlink_to(tmp_path / "secret.blf")
    (err,) = check_file(_replay_mission(folder, "frames.blf"))
    assert "leads outside" in err.message


def test_a_replay_log_inside_the_folder_is_resolved_against_the_mission_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    mission = _replay_mission(tmp_path / "mission", "logs/run.blf")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # the run starts somewhere else: the checked file is still the one opened
    options = load_mission(mission).mission.backend.options
    assert isinstance(options, ReplayOptions)
    assert options.log_path == str((tmp_path / "mission" / "logs" / "run.blf").resolve())
    assert os.path.isabs(options.log_path)


@pytest.mark.parametrize("value", ["!!float ", "!!float ''", "!!int ", "!!int ''"])
def test_an_empty_tagged_number_is_an_error_not_a_crash(value: str) -> None:
    with pytest.raises(MissionFileError) as info:
        load_mission_text(INSPECT.format(value=value), "m.yaml")
    assert "cannot be read as !!" in info.value.errors[0].message
