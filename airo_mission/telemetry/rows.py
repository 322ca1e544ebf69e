"""The typed telemetry row: one per tick, its field names are the CSV columns of ``telemetry.csv``.

The runner builds a row positionally in the fields' order through the
NamedTuple's own constructor (a ``tuple.__new__`` shortcut saved 0.0007 % of a
tick and went, issue 24), with each value's column named beside it; the golden run
(tests/test_telemetry_golden.py) checks every column, so two swapped values
fail. The CSV header is :data:`COLUMNS`, the line format
:data:`ROW_FORMAT` (fixed float formats, so the same mission and seed give a
byte-identical file). :func:`recorded` rounds a row's numbers the way the
CSV does, so anything folded from live rows (the summary) equals what a
reader of the file gets.
"""

from __future__ import annotations

from typing import NamedTuple

__all__ = ["TelemetryRow", "COLUMNS", "ROW_FORMAT", "format_row", "T_DIGITS", "ODOMETRY_DIGITS"]


class TelemetryRow(NamedTuple):
    """One control period as the engine saw and decided it (never simulator ground truth)."""

    #: frame time [s]
    t_s: float
    #: state-machine state after the tick's decision was taken (``step1_approach``)
    state: str
    #: command mode sent this tick (TORQUE, ANGLE, BRAKE, IDLE)
    mode: str
    #: potentiometer 1 (motor side) [deg]
    psi1_deg: float
    #: potentiometer 2 (joint side) [deg]
    psi2_deg: float
    #: θ3in = ψ1/R1 (eq. 1) [deg]
    theta3in_deg: float
    #: θ3 = ψ2/R2 (eq. 2) [deg]
    theta3_deg: float
    #: τ3 = Ke·(θ3in − θ3) (eqs 3-4) [Nm]
    tau3_nm: float
    #: τ3 through the RC filter [Nm]
    tau3_filtered_nm: float
    #: the active detector's view of ψ2's change [deg] (NaN: none armed)
    delta_psi2_deg: float
    #: commanded joint torque τ3d [Nm]
    tau3d_nm: float
    #: commanded joint angle θ3d [deg]
    theta3d_deg: float
    #: odometry along the pipe [m]
    odometry_m: float
    #: measured wheel speed [m/s]
    speed_mps: float
    #: the active detector's test value, in its own units (NaN: none armed)
    detector_statistic: float


COLUMNS: tuple[str, ...] = TelemetryRow._fields
ROW_FORMAT = "%.3f,%s,%s,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.5f,%.4f,%.4f\n"
#: decimals of ``t_s`` and ``odometry_m`` in ROW_FORMAT
T_DIGITS = 3
ODOMETRY_DIGITS = 5


def format_row(row: TelemetryRow) -> str:
    """The CSV line of one row."""
    return ROW_FORMAT % row
