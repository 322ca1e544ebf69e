"""What telemetry.csv's ``run_id`` and ``segment`` columns cost (issue 29 item 2): one JSON document.

Reading: ``read_telemetry`` of the same rows (course A's, repeated to
``--rows``) with and without the two columns (the previous format).
Writing: one row's ``%`` with the segment's line format (``rows.row_format``)
against the values' format alone. Each pair is timed back to back,
``--repeat`` rounds alternating, and the ratio is the median of the rounds'
ratios, so a loaded machine still gives comparable figures.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from airo_mission.engine.session import execute
from airo_mission.mission.loader import load_mission
from airo_mission.telemetry.record import read_telemetry
from airo_mission.telemetry.rows import ROW_FIELDS, ROW_FORMAT, row_format

ROOT = Path(__file__).resolve().parent.parent


def _s(f: Callable[[], object]) -> float:
    t0 = time.perf_counter()
    f()
    return time.perf_counter() - t0


def _pair(base: Callable[[], object], new: Callable[[], object], repeat: int) -> tuple[float, float, float]:
    """(base's median [s], new's median [s], median of the rounds' new/base): alternating, one round a pair."""
    rounds = [(_s(base), _s(new)) for _ in range(repeat)]
    return (statistics.median(b for b, _ in rounds), statistics.median(n for _, n in rounds),
            statistics.median(n / b for b, n in rounds))


def _files(tmp: Path, n_rows: int) -> tuple[Path, Path]:
    """(today's run directory, the previous format's) holding ``n_rows`` rows of course A, time increasing."""
    result = execute(load_mission(ROOT / "missions" / "course-A.yaml"), backend_name="sim", seed=1, record=False)
    header, *rows = result.telemetry_lines
    lines = [header] + [f"{0.05 * (i + 1):.3f}," + rows[i % len(rows)].split(",", 1)[1] for i in range(n_rows)]
    new, old = tmp / "new", tmp / "old"
    for d in (new, old):
        d.mkdir()
    (new / "telemetry.csv").write_text("".join(lines), encoding="utf-8")
    width = len(ROW_FIELDS)
    (old / "telemetry.csv").write_text(
        "".join(",".join(x.rstrip("\n").split(",")[:width]) + "\n" for x in lines), encoding="utf-8")
    return new, old


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rows", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=11)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        new, old = _files(Path(tmp), args.rows)
        read_old, read_new, read_ratio = _pair(lambda: read_telemetry(old), lambda: read_telemetry(new), args.repeat)
    row = (0.05, "step0", "TORQUE", -34.46, -46.03, -21.5, -18.4, -1.0, -1.0, math.nan, -1.0, 0.0, 0.0025, 0.05,
           math.nan)
    fmt, n = row_format("72d417ef26964c3388c4f55bfc6bfc92", 1), 200_000

    def values_only() -> None:
        for _ in range(n):
            ROW_FORMAT % row

    def with_run_columns() -> None:
        for _ in range(n):
            fmt % row

    write_old, write_new, write_ratio = _pair(values_only, with_run_columns, args.repeat)
    print(json.dumps({
        "rows": args.rows,
        "read_previous_format_s": round(read_old, 4),
        "read_s": round(read_new, 4),
        "read_ratio": round(read_ratio, 3),
        "row_format_us": round(write_new / n * 1e6, 3),
        "row_format_values_only_us": round(write_old / n * 1e6, 3),
        "row_format_ratio": round(write_ratio, 3),
    }))


if __name__ == "__main__":
    main()
