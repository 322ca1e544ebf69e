"""The typed telemetry row: one per tick, its field names are the CSV columns of ``telemetry.csv``.

The runner builds a row positionally in the fields' order through the
NamedTuple's own constructor (a ``tuple.__new__`` shortcut saved 0.0007 % of a
tick and went, issue 24), with each value's column named beside it; the golden run
(tests/test_telemetry_golden.py) checks every column, so two swapped values
fail. The CSV header is :data:`COLUMNS`: the row's fields (:data:`ROW_FIELDS`)
and then the record's own :data:`RUN_COLUMNS`, ``run_id`` and ``segment``
(which run, which segment of it: the events' ``run_id`` and ``segment``;
issue 29 item 2, docs/records.md). Those two are constant within a segment,
so they are no field of the row: :func:`row_format` puts them into the
segment's line format once, and a tick pays nothing for them. The values'
format is :data:`ROW_FORMAT` (fixed float formats, so the same mission and
seed give a byte-identical file but for the ``run_id`` column).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from typing import NamedTuple

from airo_mission.errors import ConfigError

__all__ = ["TelemetryRow", "COLUMNS", "ROW_FIELDS", "RUN_COLUMNS", "ROW_FORMAT", "row_format", "format_row",
           "is_run_id", "without_run_columns", "T_DIGITS", "ODOMETRY_DIGITS"]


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


#: the columns a tick fills: the fields of :class:`TelemetryRow` (also the ``/telemetry`` channel's keys)
ROW_FIELDS: tuple[str, ...] = TelemetryRow._fields
#: the record's columns after them: the run's id (as in events.jsonl, summary.json) and the segment (0, +1 per resume)
RUN_COLUMNS: tuple[str, ...] = ("run_id", "segment")
#: the header of telemetry.csv (a file of the previous format has only ROW_FIELDS: docs/records.md)
COLUMNS: tuple[str, ...] = ROW_FIELDS + RUN_COLUMNS
#: the line format of a row's values (ROW_FIELDS), without the newline's run columns (:func:`row_format`)
ROW_FORMAT = "%.3f,%s,%s,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%.5f,%.4f,%.4f\n"
#: decimals of ``t_s`` and ``odometry_m`` in ROW_FORMAT
T_DIGITS = 3
ODOMETRY_DIGITS = 5
#: what a run id may be: a uuid4's hex today; no comma, quote, ``%`` or newline (it goes into a CSV line format)
_RUN_ID = re.compile(r"[A-Za-z0-9._:-]{1,64}")


def is_run_id(value: object) -> bool:
    """``value`` can be a run id (the ``run_id`` column's text, :data:`_RUN_ID`)."""
    return isinstance(value, str) and _RUN_ID.fullmatch(value) is not None


def row_format(run_id: str, segment: int) -> str:
    """The line format of one segment's rows: :data:`ROW_FORMAT` with ``,run_id,segment`` before the newline.

    Built once per segment (the two values never change within one), so a
    row costs one ``%`` as before. ConfigError for a run id that could break
    the line (a checkpoint edited by hand).
    """
    if not is_run_id(run_id):
        raise ConfigError(f"run id {run_id!r} is not a run id (1 to 64 letters, digits, '.', '_', ':' or '-')")
    if isinstance(segment, bool) or not isinstance(segment, int) or segment < 0:
        raise ConfigError(f"segment {segment!r} is not a segment number (0, then +1 per resume)")
    return f"{ROW_FORMAT[:-1]},{run_id},{segment}\n"


def without_run_columns(lines: Iterable[str]) -> list[str]:
    """Telemetry lines (header included) with ``run_id`` and ``segment`` cut: what two runs of one mission and
    seed have byte for byte (each run has its own id). A line of the previous format is left as it is."""
    commas = len(COLUMNS) - 1
    return [line.rsplit(",", 2)[0] + ("\n" if line.endswith("\n") else "") if line.count(",") == commas else line
            for line in lines]


def format_row(row: TelemetryRow, run_id: str, segment: int = 0) -> str:
    """The CSV line of one row of run ``run_id``'s segment ``segment`` (tests; the recorder keeps the format)."""
    return row_format(run_id, segment) % row
