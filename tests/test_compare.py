"""compare: a recorded run beside its prediction; residuals, a plot, exit 2 on what it cannot use."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from airo_mission.calibration.compare import first_pass
from airo_mission.cli import main

ROOT = Path(__file__).resolve().parent.parent
COURSE_A = ROOT / "missions" / "course-A.yaml"


@pytest.fixture(scope="module")
def noisy_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cmp") / "run"
    assert main(["dry-run", str(COURSE_A), "--set", "psi1_sigma_deg=0.5", "--out", str(out), "--quiet"]) == 0
    return out


def test_compare_prints_steps_residuals_and_writes_a_plot(noisy_run: Path, tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    plot = tmp_path / "cmp.png"
    capsys.readouterr()
    assert main(["compare", str(noisy_run), "-o", str(plot), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [s["kind"] for s in doc["steps"]] == ["straight", "tbranch", "straight"]
    tb = doc["steps"][1]
    assert tb["recorded"]["delta_psi2_deg"] is not None and tb["predicted"]["delta_psi2_deg"] is not None
    assert set(doc["residuals"]) == {"psi1_deg", "psi2_deg", "theta3_deg", "tau3_nm"}
    # the recorded robot's ψ1 noise (0.5°) against the default 0.25°: residual std near sqrt(0.5² + 0.25²)
    psi1_std = doc["residuals"]["psi1_deg"]["std"]
    assert psi1_std > 0.45
    # with the recorded robot's own noise the prediction's residuals widen accordingly
    capsys.readouterr()
    assert main(["compare", str(noisy_run), "--set", "psi1_sigma_deg=0.5", "-o", str(plot), "--json"]) == 0
    same = json.loads(capsys.readouterr().out)
    assert same["residuals"]["psi1_deg"]["std"] > psi1_std
    assert same["prediction_seed"] == doc["prediction_seed"] != json.loads(
        (noisy_run / "summary.json").read_text())["seed"]


def test_compare_human_output(noisy_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    capsys.readouterr()
    assert main(["compare", str(noisy_run), "-o", str(tmp_path / "c.png")]) == 0
    out = capsys.readouterr().out
    assert "residuals, recorded - predicted" in out and "psi2_deg" in out and "tbranch" in out


def test_compare_refuses_unusable_directories(noisy_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compare", str(tmp_path / "nope")]) == 2
    assert "not a run directory" in capsys.readouterr().err
    broken = tmp_path / "broken"
    shutil.copytree(noisy_run, broken)
    (broken / "mission.yaml").unlink()
    assert main(["compare", str(broken)]) == 2
    err = capsys.readouterr().err
    assert "cannot compare" in err and "mission.yaml" in err and "Traceback" not in err
    shutil.copy(noisy_run / "mission.yaml", broken / "mission.yaml")
    (broken / "summary.json").unlink()
    assert main(["compare", str(broken)]) == 2
    assert "summarize" in capsys.readouterr().err


def test_first_pass_keeps_each_chainage_once() -> None:
    import numpy as np

    odo = np.array([0.0, 0.1, 0.2, 0.15, 0.1, 0.15, 0.2, 0.25, 0.3])
    assert first_pass(odo).tolist() == [0, 1, 2, 7, 8]
