"""A golden run: course D, seed 1, every telemetry column checked by name against a recorded file.

The row is typed (``TelemetryRow``, built by keyword), and this test pins
what each column holds: swapping the values of two columns (τ3d and θ3d,
ψ1 and ψ2, ...) makes it fail and names the columns. The golden file was
recorded with the engine before the engine-core refactor and is
byte-identical to what the refactored engine writes (issue 29 added the
``run_id`` and ``segment`` columns: the values' columns stayed byte-identical).
``run_id`` is each run's own: it is checked against the run's summary, not
the golden file's. Regenerate it only for a deliberate change of the
simulator or the engine, and say so in the commit.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import pytest

from airo_mission.engine.session import execute
from airo_mission.mission.loader import load_mission
from airo_mission.robot.params import RobotParams
from airo_mission.telemetry.rows import COLUMNS, ROW_FIELDS, RUN_COLUMNS, TelemetryRow

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = Path(__file__).resolve().parent / "golden" / "course-D-seed1-telemetry.csv"


def _table(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


@pytest.fixture(scope="module")
def run() -> tuple[list[dict[str, str]], str]:
    result = execute(load_mission(ROOT / "missions" / "course-D.yaml"), backend_name="sim", seed=1, record=False)
    assert result.summary["result"] == "completed"
    return _table("".join(result.telemetry_lines)), result.summary["run_id"]


@pytest.fixture(scope="module")
def run_rows(run: tuple[list[dict[str, str]], str]) -> list[dict[str, str]]:
    return run[0]


def test_columns_are_the_row_type_fields_then_the_run_columns() -> None:
    assert ROW_FIELDS == TelemetryRow._fields
    assert COLUMNS == (*TelemetryRow._fields, "run_id", "segment") and RUN_COLUMNS == ("run_id", "segment")
    assert GOLDEN.read_text().splitlines()[0] == ",".join(COLUMNS)


def test_every_row_names_the_runs_id_and_segment_0(run: tuple[list[dict[str, str]], str]) -> None:
    rows, run_id = run
    assert len(run_id) == 32 and {r["run_id"] for r in rows} == {run_id}
    assert {r["segment"] for r in rows} == {"0"}


@pytest.mark.parametrize("column", [*ROW_FIELDS, "segment"])
def test_each_column_matches_the_golden_run(run_rows: list[dict[str, str]], column: str) -> None:
    golden = _table(GOLDEN.read_text())
    assert len(run_rows) == len(golden) > 300
    for k, (got, want) in enumerate(zip(run_rows, golden, strict=True)):
        assert got[column] == want[column], f"row {k} column {column}: {got[column]} != golden {want[column]}"


def test_columns_hold_what_their_names_say(run_rows: list[dict[str, str]]) -> None:
    """Independent of the golden file: the sensing chain and the commands, column by column."""
    robot = RobotParams()
    modes = set()
    armed = 0
    for r in run_rows:
        f = {k: float(v) for k, v in r.items() if k not in ("state", "mode", "run_id")}
        assert f["theta3in_deg"] == pytest.approx(f["psi1_deg"] / robot.pot1_gear_ratio, abs=1e-3)  # eq. 1
        assert f["theta3_deg"] == pytest.approx(f["psi2_deg"] / robot.pot2_gear_ratio, abs=1e-3)  # eq. 2
        tau = robot.sea_stiffness_nm_per_deg * (f["theta3in_deg"] - f["theta3_deg"])  # eqs 3-4
        assert f["tau3_nm"] == pytest.approx(tau, abs=2e-3)
        modes.add(r["mode"])
        if r["mode"] == "TORQUE":
            assert f["tau3d_nm"] == -1.0 and f["theta3d_deg"] == 0.0
        if r["mode"] == "ANGLE":
            # eq. 17 with α = 35, β = 15: θ3d in [β − α, β + α]
            assert -20.0 - 1e-9 <= f["theta3d_deg"] <= 50.0 + 1e-9
        if r["state"].endswith("_approach"):
            armed += math.isfinite(f["delta_psi2_deg"]) and math.isfinite(f["detector_statistic"])
        else:  # no detector armed outside the approach
            assert math.isnan(f["delta_psi2_deg"]) and math.isnan(f["detector_statistic"])
    assert {"TORQUE", "ANGLE"} <= modes
    approach = sum(1 for r in run_rows if r["state"].endswith("_approach"))
    # each attempt's approach re-arms the detector: all but its moving average's warm-up (min_samples 10)
    approaches = sum(
        1 for a, b in zip([{"state": ""}, *run_rows], run_rows, strict=False)
        if b["state"].endswith("_approach") and not a["state"].endswith("_approach")
    )
    assert armed >= approach - 10 * approaches
    times = [float(r["t_s"]) for r in run_rows]
    assert times == sorted(times) and all(abs(b - a - 0.05) < 1e-6 for a, b in zip(times, times[1:], strict=False))
    odo = [float(r["odometry_m"]) for r in run_rows]
    assert odo[-1] > 1.0 and all(b >= a - 1e-9 for a, b in zip(odo[:100], odo[1:100], strict=False))
