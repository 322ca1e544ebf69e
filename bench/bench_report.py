"""Time to build the inspection report of a 10-minute run (target: under 5 s).

Makes the run by a real dry-run of a long mission (a 14 m route with a bend,
a T-branch, two inspection stops and the return to the entry: about 12,000
ticks of 50 ms), then times ``build_report`` for HTML (and PDF when the
``report`` extra is installed), best of three, each from the run directory
alone. Prints one JSON document; the ratio ``sim_s_per_report_s`` says how
many seconds of run one second of report building covers.
"""

from __future__ import annotations

import contextlib
import json
import sys
import tempfile
import time
from pathlib import Path

from airo_mission.cli import main
from airo_mission.report.builder import build_report

TARGET_S = 5.0
PIPE = """version: 1
name: long-route
inner_diameter_m: 0.104
segments:
  - straight: {length_m: 6.0}
  - bend: {angle_deg: 90, radius_m: 0.15, plane_deg: 0}
  - straight: {length_m: 6.0}
  - tee: {entry: main, exit: branch}
  - straight: {length_m: 3.0}
"""
MISSION = """version: 1
name: long-route
pipe: pipe.yaml
backend:
  sim: {seed: 21}
control: {torque_nm: -1.0, speed_mps: 0.05}
job: {site: bench, pipe_id: L-1, client: bench, operator: bench}
steps:
  - straight: {distance_m: 3.0}
  - inspect: {label: "joint 1", dwell_s: 34}
  - straight: {distance_m: 2.9}
  - bend: {angle_deg: 90, plane_deg: 0}
  - straight: {distance_m: 5.8}
  - tbranch:
      exit: branch
      trajectory: {alpha_deg: 35, beta_deg: 15, omega_rad_s: 1.6}
      detector: {moving_average: {threshold_deg: 1.0, min_samples: 10}}
      search_m: 0.5
      retry: {attempts: 5, backoff_m: 0.25}
  - straight: {distance_m: 1.0}
  - inspect: {label: "branch", dwell_s: 34}
  - return: {to: entry}
"""


def _best_of(n: int, fn: object) -> float:
    best = float("inf")
    for _ in range(n):
        t0 = time.perf_counter()
        fn()  # type: ignore[operator]
        best = min(best, time.perf_counter() - t0)
    return best


def main_bench() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        (base / "pipe.yaml").write_text(PIPE)
        (base / "long.yaml").write_text(MISSION)
        run = base / "run"
        with contextlib.redirect_stdout(sys.stderr):  # stdout holds only this benchmark's document
            code = main(["dry-run", str(base / "long.yaml"), "--out", str(run)])
        summary = json.loads((run / "summary.json").read_text())
        ticks = int(summary.get("ticks", 0))
        html_s = _best_of(3, lambda: build_report(run, "html"))
        size = len(build_report(run, "html"))
        pdf_s = None
        try:
            import weasyprint  # noqa: F401

            pdf_s = round(_best_of(1, lambda: build_report(run, "pdf")), 3)
        except (ImportError, OSError):
            pass
    sim_s = float(summary.get("sim_time_s", 0.0))
    doc = {
        "benchmark": "report",
        "run": {"exit_code": code, "result": summary.get("result"), "ticks": ticks, "sim_time_s": sim_s},
        "html_s": round(html_s, 3),
        "html_bytes": size,
        "pdf_s": pdf_s,
        "target_s": TARGET_S,
        "sim_s_per_report_s": round(sim_s / html_s, 1) if html_s > 0 else None,
        "meets_target": html_s < TARGET_S and (pdf_s is None or pdf_s < TARGET_S),
    }
    print(json.dumps(doc, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main_bench())
