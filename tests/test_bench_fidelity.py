"""bench/bench_fidelity.py: one JSON document, the centre and the band's points, real trials (tiny)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_band_json_has_the_centre_and_each_point(tmp_path: Path) -> None:
    png = tmp_path / "band.png"
    proc = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "bench_fidelity.py"), "--trials", "1", "--seeds", "0",
         "--band-courses", "D", "--only", "gravity_preload_fraction", "--png", str(png)],
        capture_output=True, text=True, timeout=600, cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert set(doc["centre"]["courses"]) == set("ABCDEFGHIJ")
    assert doc["baselines"]["constant"] < doc["baselines"]["two_rate_in_sample"]
    assert [b["point"] for b in doc["band"]] == ["gravity_preload_fraction=0.45", "gravity_preload_fraction=0.55"]
    for point in doc["band"]:
        assert set(point["courses"]) == {"D"} and len(point["courses_from_centre"]) == 9
        assert isinstance(point["log_likelihood"], float)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    bad = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_fidelity.py"), "--trials", "0"],
                         capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert bad.returncode == 2 and "must be positive" in bad.stderr


def test_late_detail_reports_each_mode_in_the_papers_observables() -> None:
    """bench/bench_late_detail.py: modes add up to the trials; each mode says where the switch and turn came."""
    proc = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "bench_late_detail.py"), "--course", "D", "--trials", "4", "--seeds", "0"],
        capture_output=True, text=True, timeout=600, cwd=ROOT,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["window_mm"] == 52.0 and doc["release_travel_mm"] == 32.5
    assert sum(doc["modes"].values()) == doc["n"] == 4
    for mode, count in doc["modes"].items():
        assert doc[mode]["max_delta_psi2_by_horizon_deg"]["n"] == count
        if mode == "late":  # the turn started past the window, by definition
            assert doc[mode]["turn_past_window_mm"]["min"] >= 0.0
    bad = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_late_detail.py"), "--course", "Z"],
                         capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert bad.returncode == 2 and "--course" in bad.stderr


def test_swept_deadline_is_the_front_pairs_not_the_window() -> None:
    """bench/bench_swept_deadline.py: the last switch that takes the branch, the swept model against the window."""
    def run(*args: str) -> dict:
        proc = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_swept_deadline.py"), "--courses", "D", *args],
                              capture_output=True, text=True, timeout=300, cwd=ROOT)
        assert proc.returncode == 0, proc.stderr
        return dict(json.loads(proc.stdout)["courses"]["D"])

    swept, window = run(), run("--robot", "airo-5.2")
    assert swept["first_failed"]["reason"] == window["first_failed"]["reason"] == "late"
    # the front pair's limit (~150 mm past the edge) against the window's 52 mm turn start
    assert swept["last_passed"]["switch_past_edge_mm"] > 120.0 > 52.0 > window["last_passed"]["switch_past_edge_mm"]
    assert swept["last_passed"]["s_after_release"] > 1.5
    bad = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_swept_deadline.py"), "--robot", "airo-9"],
                         capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert bad.returncode == 2 and bad.stderr.startswith("error: ") and len(bad.stderr.strip().splitlines()) == 1
