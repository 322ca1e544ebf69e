"""``airo-mission transient``: JSON contract, sweeps, plots, bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from airo_mission.cli import main

KEYS = {"t_s", "n3_N", "n3_initial_N", "n3_at_0_2s_N", "n3_final_N", "delta_theta3_deg", "delta_psi2_deg", "params"}


def _json(capsys: pytest.CaptureFixture[str], argv: list[str]) -> dict:
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_json_document(capsys: pytest.CaptureFixture[str]) -> None:
    doc = _json(capsys, ["transient", "--json"])
    assert KEYS <= set(doc)
    assert len(doc["t_s"]) == len(doc["n3_N"]) > 100
    assert doc["n3_initial_N"] == pytest.approx(35.5, rel=0.05)
    assert doc["delta_psi2_deg"] == pytest.approx(1.48, rel=0.05)
    assert doc["params"]["spring_stiffness_nm_per_deg"] == pytest.approx(0.0116)


def test_set_and_gamma_change_the_result(capsys: pytest.CaptureFixture[str]) -> None:
    base = _json(capsys, ["transient", "--json"])
    stiff = _json(capsys, ["transient", "--json", "--set", "spring_stiffness_nm_per_deg=0.03"])
    tilted = _json(capsys, ["transient", "--json", "--gamma-deg", "45"])
    assert stiff["params"]["spring_stiffness_nm_per_deg"] == pytest.approx(0.03)
    assert stiff["n3_initial_N"] - stiff["n3_at_0_2s_N"] > base["n3_initial_N"] - base["n3_at_0_2s_N"]
    assert tilted["params"]["gamma_deg"] == pytest.approx(45.0)
    assert tilted["n3_initial_N"] != pytest.approx(base["n3_initial_N"])


def test_sweep_gives_runs_and_a_plot(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    plot = tmp_path / "n3.png"
    doc = _json(
        capsys,
        ["transient", "--json", "--sweep", "spring_natural_angle_deg=90,112,150", "--plot", str(plot)],
    )
    assert [r["params"]["spring_natural_angle_deg"] for r in doc["runs"]] == [90.0, 112.0, 150.0]
    assert all(KEYS <= set(r) for r in doc["runs"])
    drops = [r["n3_initial_N"] - r["n3_at_0_2s_N"] for r in doc["runs"]]
    assert drops == sorted(drops)
    assert plot.stat().st_size > 1000 and plot.read_bytes()[:4] == b"\x89PNG"


def test_human_output(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["transient", "--reading", "swinging"]) == 0
    out = capsys.readouterr().out
    assert "Δψ2" in out and "N at 0.2 s" in out


@pytest.mark.parametrize(
    "argv",
    [
        ["transient", "--set", "spring_stifness=0.02"],
        ["transient", "--sweep", "spring_stifness=0.01,0.02"],
        ["transient", "--set", "spring_stiffness_nm_per_deg=abc"],
        ["transient", "--sweep", "gamma_deg"],
        ["transient", "--set", "spring_stiffness_nm_per_deg=-1"],
        ["transient", "--t-end-s", "0"],
    ],
)
def test_bad_input_exits_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "error" in err and "Traceback" not in err


def test_unknown_name_suggests(capsys: pytest.CaptureFixture[str]) -> None:
    main(["transient", "--set", "spring_stifness_nm_per_deg=0.02"])
    assert "did you mean 'spring_stiffness_nm_per_deg'" in capsys.readouterr().err
