"""Warnings and how-to-fix messages beyond the golden files: where they fire and where they must not."""

from __future__ import annotations

from pathlib import Path

import pytest

from airo_mission.errors import MissionFileError
from airo_mission.mission.loader import check_file_report, load_mission_text
from airo_mission.mission.units import number_advice

REPO = Path(__file__).resolve().parent.parent


@pytest.mark.parametrize(("field", "raw", "expected"), [
    ("distance_m", "250 mm", "write 0.25 for 250 mm"),
    ("distance_m", "4in", "write 0.1016 for 4 in"),
    ("alpha_deg", "0.6 rad", "write 34.38 for 0.6 rad"),
    ("omega_rad_s", "90 deg/s", "write 1.571 for 90 deg/s"),
    ("timeout_s", "2 min", "write 120 for 2 min"),
    ("distance_m", "0,25 m", "write 0.25 (a decimal point, not a comma)"),
    ("torque_nm", "-1 Nm", "the unit is in the field name (torque_nm is in newton-metres); write -1"),
    ("distance_m", "3 s", "s is not a unit of length"),
    ("dwell_s", "10 kg", "dwell_s is in seconds; write the number alone"),
])
def test_number_advice(field: str, raw: str, expected: str) -> None:
    advice = number_advice(field, raw)
    assert advice is not None and advice.startswith(f"'{raw}' is not a number")
    assert expected in advice


@pytest.mark.parametrize("raw", ["1e3", "fast", "", "nan"])
def test_no_unit_advice_for_other_text(raw: str) -> None:
    assert number_advice("distance_m", raw) is None


def _errors(text: str) -> list[tuple[int, int, str, str]]:
    with pytest.raises(MissionFileError) as info:
        load_mission_text(text, "m.yaml")
    return [(e.line, e.column, e.path, e.message) for e in info.value.errors]


def test_a_decimal_comma_in_braces_is_one_error_at_the_value() -> None:
    text = "version: 1\nname: t\nsteps:\n  - straight: {distance_m: 1,25, speed_mps: 0.01}\n"
    ((line, col, path, message),) = _errors(text)
    assert (line, col, path) == (4, 28, "steps.0.straight.distance_m")
    assert "write 1.25 with a decimal point" in message


@pytest.mark.parametrize("flow", ["{distance_m: 1, speed_mps: 2}", "{distance_m: 1 ,speed_mps: 2}"])
def test_an_ordinary_comma_is_not_a_decimal_comma(flow: str) -> None:
    messages = [m for *_, m in _errors(f"version: 1\nname: t\nsteps:\n  - straight: {flow}\n")]
    assert not any("decimal point" in m for m in messages)  # speed 2 m/s is over the maximum instead


def test_a_list_with_commas_is_a_list() -> None:
    text = "version: 1\nname: t\nsteps:\n  - tbranch: {exit: branch, retry: {attempts: 3, adapt: {backoff_m: [0,3]}}}\n"
    messages = [m for *_, m in _errors(text)]
    assert not any("decimal point" in m for m in messages)


def _warnings(tmp_path: Path, text: str) -> list[tuple[str, str]]:
    path = tmp_path / "m.yaml"
    path.write_text(text)
    errors, warnings = check_file_report(path)
    assert errors == []
    return [(w.path, w.message) for w in warnings]


def test_back_off_from_an_adapt_list_is_checked_per_attempt(tmp_path: Path) -> None:
    text = ("version: 1\nname: t\nsteps:\n  - tbranch:\n      exit: branch\n      search_m: 0.4\n"
            "      retry: {attempts: 4, backoff_m: 0.1, adapt: {backoff_m: [0.5, 0.4, 0.3]}}\n")
    # attempt 1 and 2 back off 0.5 and 0.4 (fine); attempt 3 backs off 0.3 (the 4th never backs off)
    ((path, message),) = _warnings(tmp_path, text)
    assert path == "steps.0.tbranch.retry.adapt.backoff_m.2"
    assert message.startswith("back-off 0.3 m is shorter than search_m 0.4 m")


def test_one_attempt_never_backs_off(tmp_path: Path) -> None:
    text = "version: 1\nname: t\nsteps:\n  - tbranch: {exit: branch, retry: {attempts: 1, backoff_m: 0.1}}\n"
    assert _warnings(tmp_path, text) == []


def test_a_mapped_tee_is_not_judged_by_its_search_window_or_back_off(tmp_path: Path) -> None:
    """With a pipe map the window is anchored at the junction and a tee passed straight is not searched."""
    pipes = tmp_path / "pipes"
    pipes.mkdir()
    (pipes / "p.yaml").write_text(
        "version: 1\nname: p\ninner_diameter_m: 0.104\nsegments:\n  - straight: {length_m: 0.5}\n"
        "  - tee: {entry: main, exit: branch}\n  - straight: {length_m: 0.3}\n"
        "  - bend: {angle_deg: 90, radius_m: 0.15}\n  - straight: {length_m: 0.5}\n")
    text = ("version: 1\nname: t\npipe: pipes/p.yaml\nsteps:\n  - straight: {distance_m: 0.3}\n"
            "  - tbranch: {exit: branch, search_m: 0.8, retry: {attempts: 2, backoff_m: 0.8}}\n")
    assert _warnings(tmp_path, text) == []
    straight = text.replace("exit: branch", "exit: main")
    (pipes / "p.yaml").write_text((pipes / "p.yaml").read_text().replace("exit: branch", "exit: main"))
    assert _warnings(tmp_path, straight) == []
    short = straight.replace("backoff_m: 0.8", "backoff_m: 0.2")  # would creep without a map: anchored here
    assert _warnings(tmp_path, short) == []


def test_a_default_timeout_is_never_warned_about(tmp_path: Path) -> None:
    text = ("version: 1\nname: t\ncontrol: {speed_mps: 0.0125}\nsteps:\n"
            "  - tbranch: {exit: branch, retry: {attempts: 2, backoff_m: 0.5}}\n")
    assert _warnings(tmp_path, text) == []


#: the example written as a newcomer would (search_m 0.5 at a tee 40 m in): the engine widens the window
#: itself, and validate tells the person the value to write (issue 26 item 1)
NEWCOMER = {"long-main.yaml": "search_m"}


def test_the_example_missions_have_no_errors_and_only_the_back_off_warning() -> None:
    for path in sorted((REPO / "missions").glob("*.yaml")):
        errors, warnings = check_file_report(path)
        assert errors == [], path
        allowed = ("retry.backoff_m", NEWCOMER.get(path.name, "retry.backoff_m"))
        assert all(w.path.endswith(allowed) for w in warnings), (path, warnings)
    _, warnings = check_file_report(REPO / "missions" / "long-main.yaml")
    assert any(w.path.endswith("search_m") and "write search_m: 0.85" in w.message for w in warnings)


def test_the_defaults_never_warn_and_back_off_follows_search_m(tmp_path: Path) -> None:
    text = "version: 1\nname: t\nsteps:\n  - tbranch: {exit: branch, search_m: 0.4}\n  - tbranch: {exit: main}\n"
    assert _warnings(tmp_path, text) == []
    steps = load_mission_text(text, "m.yaml").mission.steps
    assert [s.tbranch.retry.backoff_m for s in steps] == [0.4, 0.5]  # type: ignore[union-attr]
