"""Command-line values: --seed, --detector, --set/--sweep ranges, strict JSON, plot paths (issue 19)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from airo_mission.cli import main
from airo_mission.errors import ConfigError
from airo_mission.parameter_ranges import check_parameter_range, parameter_range
from airo_mission.values import (
    parse_detector,
    parse_finite,
    parse_seed,
)

ROOT = Path(__file__).resolve().parent.parent
COURSE_B = ROOT / "missions" / "course-B.yaml"
SURVEY = ROOT / "missions" / "survey.yaml"


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert lines and "Traceback" not in err, err
    assert lines[-1].startswith(("airo-mission: error: ", "airo-mission dry-run: error: ")), err
    return lines[-1]


@pytest.mark.parametrize("seed", ["-1", str(2**63), str(-(2**70))])
def test_a_bad_seed_is_refused_before_any_run_directory(
    seed: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["dry-run", str(SURVEY), "--seed", seed]) == 2
    assert "--seed expects an integer in [0, 2**63)" in _one_line(capsys.readouterr().err)
    assert main(["dry-run", str(SURVEY), "--seed", seed, "--out", str(tmp_path / "o")]) == 2
    assert main(["campaign", str(SURVEY), "--trials", "1", "--seed", seed]) == 2
    capsys.readouterr()
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("", "--detector expects NAME[:k=v,...]"),
        ("   ", "--detector expects NAME[:k=v,...]"),
        ("moving_average:", "nothing after ':'"),
        ("moving_average:threshold_deg=inf", "values must be finite"),
        ("moving_average:threshold_deg=nan", "values must be finite"),
        ("moving_average:threshold_deg=-Infinity", "values must be finite"),
        ("moving_average:threshold_deg=1e999", "values must be finite"),
        ("moving_average:threshold_deg=1,threshold_deg=2", "'threshold_deg' is given twice"),
        ("moving_average:threshold_deg=1,,min_samples=3", "an empty parameter between commas"),
        ("moving_average:threshold_deg=", "empty value"),
        ("moving_average:threshold_deg=" + "9" * 5000, "longer than 64 characters"),
    ],
)
def test_bad_detector_specs_are_refused_with_one_line(
    spec: str, message: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(ConfigError, match=message.replace("[", r"\[").replace("(", r"\(")):
        parse_detector(spec)
    monkeypatch.chdir(tmp_path)
    assert main(["dry-run", str(COURSE_B), "--detector", spec]) == 2
    line = _one_line(capsys.readouterr().err)
    assert message in line and len(line) < 300
    assert not (tmp_path / "runs").exists()


def test_a_good_detector_spec_still_parses() -> None:
    assert parse_detector("cusum:threshold_sigma=4,min_samples=3,adaptive=true") == {
        "cusum": {"threshold_sigma": 4, "min_samples": 3, "adaptive": True}
    }
    assert parse_detector("sea_torque") == {"sea_torque": {}}


def test_every_settable_robot_parameter_has_a_range_holding_the_airo_value() -> None:
    from airo_mission.robot.params import RobotParams

    robot = RobotParams()
    for name in RobotParams.model_fields:
        if name == "name":
            continue
        bounds = parameter_range(name)
        assert bounds is not None, name
        assert bounds[0] <= getattr(robot, name) <= bounds[1], name
    with pytest.raises(ConfigError, match=r"outside the physical range"):
        check_parameter_range("spring_stiffness_nm_per_deg", 1e300)
    with pytest.raises(ConfigError, match=r"outside the physical range"):
        check_parameter_range("gamma_deg", 400.0, "--gamma-deg")


@pytest.mark.parametrize(
    "argv",
    [
        ["transient", "--json", "--set", "spring_stiffness_nm_per_deg=1e300"],
        ["transient", "--json", "--set", "link4_mass_kg=1e-300"],
        ["transient", "--json", "--sweep", "rubber_exponent=2,1e300"],
        ["transient", "--json", "--gamma-deg", "1e300"],
        ["transient", "--json", "--set", "torque_nm=-1e9"],
        ["campaign", str(SURVEY), "--trials", "1", "--jobs", "1", "--set", "spring_stiffness_nm_per_deg=1e300"],
        ["campaign", str(SURVEY), "--trials", "1", "--jobs", "1", "--sweep", "rubber_ref_force_n=50,1e300"],
    ],
)
def test_values_outside_the_physical_range_are_refused(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert "outside the physical range" in _one_line(captured.err)


def _strict(text: str) -> object:
    def refuse(token: str) -> None:
        raise AssertionError(f"non-JSON token {token} in the output")

    return json.loads(text, parse_constant=refuse)


def test_json_output_is_strict_at_the_range_edges(capsys: pytest.CaptureFixture[str]) -> None:
    lo, hi = parameter_range("spring_stiffness_nm_per_deg") or (0.0, 0.0)
    for value in (lo, hi):
        assert main(["transient", "--json", "--set", f"spring_stiffness_nm_per_deg={value!r}"]) == 0
        doc = _strict(capsys.readouterr().out)
        assert isinstance(doc, dict) and "n3_N" in doc


def test_json_text_maps_non_finite_numbers_to_null() -> None:
    from airo_mission.output_files import json_text

    assert json.loads(json_text({"a": float("nan"), "b": [1.0, float("inf")], "c": (2, -float("inf"))})) == {
        "a": None, "b": [1.0, None], "c": [2, None]
    }


@pytest.mark.parametrize(
    ("name", "message"),
    [("adir", "is a directory"), ("noext", "must end in one of"), ("plot.jpeg", "must end in one of"),
     ("missing/p.png", "does not exist")],
)
def test_transient_plot_refuses_a_path_it_would_not_write_as_named(
    name: str, message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "adir").mkdir()
    before = sorted(p.name for p in tmp_path.rglob("*"))
    assert main(["transient", "--plot", str(tmp_path / name)]) == 2
    assert message in _one_line(capsys.readouterr().err)
    assert sorted(p.name for p in tmp_path.rglob("*")) == before


def test_transient_plot_refuses_a_device(capsys: pytest.CaptureFixture[str]) -> None:
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full")
    assert main(["transient", "--plot", "/dev/full"]) == 2
    assert "must end in one of" in _one_line(capsys.readouterr().err)


@pytest.mark.parametrize(("suffix", "magic"), [(".png", b"\x89PNG"), (".PDF", b"%PDF"), (".svg", b"<?xml")])
def test_transient_plot_writes_exactly_the_file_it_names(
    suffix: str, magic: bytes, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    target = tmp_path / f"response{suffix}"
    assert main(["transient", "--plot", str(target)]) == 0
    assert f"plot written to {target}" in capsys.readouterr().out
    assert sorted(p.name for p in tmp_path.iterdir()) == [target.name]  # no .png appended, no .tmp left
    assert target.read_bytes().startswith(magic)


def test_the_plotted_angles_pass_through_the_reported_values() -> None:
    from airo_mission.backends.sim.contact_loss import ContactLossInputs
    from airo_mission.backends.sim.transient import transient_report
    from airo_mission.commands.transient_plot import angle_curves_deg
    from airo_mission.robot.params import RobotParams

    robot = RobotParams()
    rep = transient_report(robot, ContactLossInputs(), t_end_s=1.0)
    theta, psi = angle_curves_deg(rep, robot)
    at = rep["t_s"].index(0.2)
    assert theta[0] == pytest.approx(0.0, abs=1e-12)
    assert theta[at] == pytest.approx(rep["delta_theta3_deg"], rel=1e-3)
    assert psi[at] == pytest.approx(rep["delta_psi2_deg"], rel=1e-3)


def test_number_parsers_refuse_what_would_break_later() -> None:
    with pytest.raises(ConfigError, match="longer than"):
        parse_finite("1" * 5000, "--set x")
    with pytest.raises(ConfigError, match="finite"):
        parse_finite("1e999", "--set x")
    assert parse_seed(" 42 ") == 42
    for bad in ("-1", "4.5", "0x10", "٣", "9" * 100):
        with pytest.raises(ConfigError):
            parse_seed(bad)


def test_campaign_plot_path_is_checked_before_any_trial(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["campaign", str(SURVEY), "--trials", "1", "--jobs", "1", "--plot", str(tmp_path / "noext")]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and "must end in one of" in _one_line(captured.err)
    assert list(tmp_path.iterdir()) == []
    target = tmp_path / "rates.svg"
    assert main(["campaign", str(SURVEY), "--trials", "1", "--jobs", "1", "--plot", str(target)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rates.svg"]


def test_a_model_switch_takes_zero_or_one(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # a bool robot field (the swept turn model): [0, 0] from its default would refuse the switch itself
    assert parameter_range("swept_turn_model") == (0.0, 1.0)
    assert check_parameter_range("swept_turn_model", 1.0) == 1.0
    with pytest.raises(ConfigError, match=r"a switch, 0 \(false\) or 1 \(true\)"):
        check_parameter_range("swept_turn_model", 0.5)
    mission = str(ROOT / "missions" / "course-D.yaml")
    assert main(["dry-run", mission, "--quiet", "--out", str(tmp_path / "a"), "--set", "swept_turn_model=1"]) == 0
    capsys.readouterr()
    assert main(["dry-run", mission, "--quiet", "--out", str(tmp_path / "b"), "--set", "swept_turn_model=2"]) == 2
    assert "a switch" in _one_line(capsys.readouterr().err)
