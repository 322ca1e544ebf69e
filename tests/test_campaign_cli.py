"""``airo-mission campaign``: the JSON contract, executors that agree, outputs and input errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from airo_mission.cli import main

MISSIONS = Path(__file__).resolve().parent.parent / "missions"
TWO = [str(MISSIONS / "course-D.yaml"), str(MISSIONS / "course-G.yaml")]
CONTRACT = {
    "mission", "name", "first_attempt_rate", "first_attempt_ci", "mission_success_rate",
    "mean_attempts", "latency_s", "false_triggers", "undetected_junctions", "traverse_failures",
}


def _campaign(capsys, *args: str) -> dict:
    code = main(["campaign", *TWO, "--trials", "6", "--seed", "5", "--json", *args])
    out = capsys.readouterr()
    assert code == 0, out.err
    return json.loads(out.out)


def _rates(doc: dict) -> list:
    return [doc["missions"], doc.get("sweep")]


def test_same_seed_same_numbers_on_every_executor(capsys) -> None:
    one = _campaign(capsys, "--jobs", "1")
    two = _campaign(capsys, "--jobs", "2")
    assert one["campaign"]["executor"] == "local:1" and two["campaign"]["executor"] == "local:2"
    assert _rates(one) == _rates(two)
    pytest.importorskip("distributed")
    dask = _campaign(capsys, "--dask-local", "--jobs", "2")
    assert dask["campaign"]["executor"] == "dask-local:2"
    assert _rates(dask) == _rates(one)


def test_json_contract_and_seed_sensitivity(capsys) -> None:
    doc = _campaign(capsys, "--jobs", "1")
    assert doc["campaign"]["trials"] == 6 and doc["campaign"]["seed"] == 5
    assert [m["name"] for m in doc["missions"]] == ["course-D", "course-G"]  # order given
    for m in doc["missions"]:
        assert CONTRACT <= set(m)
        assert set(m["latency_s"]) == {"median", "p95"}
        lo, hi = m["first_attempt_ci"]
        assert 0.0 <= lo <= m["first_attempt_rate"] <= hi <= 1.0
        assert 1.0 <= m["mean_attempts"] <= 5.0
        assert sum(m["attempts_histogram"].values()) == 6
    other = main(["campaign", TWO[0], "--trials", "6", "--seed", "6", "--json", "--jobs", "1"])
    doc6 = json.loads(capsys.readouterr().out)
    assert other == 0
    # A different campaign seed draws different noise (latencies are continuous).
    assert doc6["missions"][0]["latency_s"] != doc["missions"][0]["latency_s"]


def test_sweep_out_dir_and_plot(capsys, tmp_path: Path) -> None:
    plot = tmp_path / "rate.png"
    code = main([
        "campaign", TWO[1], "--trials", "4", "--jobs", "1", "--sweep", "threshold_deg=0.2,1.0,20",
        "--out", str(tmp_path / "out"), "--plot", str(plot),
    ])
    out = capsys.readouterr()
    assert code == 0, out.err
    assert "sweep over threshold_deg" in out.out and "course-G" in out.out
    doc = json.loads((tmp_path / "out" / "campaign.json").read_text())
    points = doc["sweep"]["missions"][0]["points"]
    assert [p["value"] for p in points] == [0.2, 1.0, 20.0]
    # A threshold nothing can reach never passes; one under the noise triggers early.
    assert points[2]["first_attempt_rate"] == 0.0 and points[2]["undetected_junctions"] > 0
    assert points[0]["false_triggers"] > points[1]["false_triggers"]
    for png in (plot, tmp_path / "out" / "campaign.png", tmp_path / "out" / "sweep.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--sweep", "treshold_deg=1,2"], "did you mean 'threshold_deg'"),
        (["--sweep", "threshold_deg=1,x"], "'x' is not a number"),
        (["--sweep", "spring_stiffness_nm_per_deg=-0.1"], "outside the physical range"),
        (["--sweep", "threshold_deg=1,0"], "threshold_deg=0: mission 'course-D'"),
        (["--set", "spring_stifness_nm_per_deg=0.03"], "did you mean 'spring_stiffness_nm_per_deg'"),
        (["--set", "threshold_deg"], "NAME=VALUE"),
        (["--trials", "0"], "--trials"),
        (["--seed", "-3"], "--seed"),
        (["--jobs", "0"], "--jobs"),
        (["--sweep", "threshold_sigma=3.5"], "detector 'moving_average' attempt 1: threshold_sigma: Extra inputs"),
        (["--detector", "sea_torqe"], "did you mean 'sea_torque'"),
        (["--detector", "sea_torque:threshold_sigma=-1"], "threshold_sigma: Input should be greater than 0"),
        (["--detector", ":threshold_sigma=4"], "--detector expects NAME[:k=v,...]"),
    ],
)
def test_bad_options_exit_2(capsys, args: list[str], message: str) -> None:
    base = ["campaign", TWO[0], "--trials", "2"]
    code = main(base + args)
    err = capsys.readouterr().err
    assert code == 2
    assert message in err


def test_invalid_mission_exits_2_with_the_loader_messages(capsys, tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nname: bad\nsteps:\n  - straight: {distance_m: -1}\n")
    code = main(["campaign", TWO[0], str(bad), "--trials", "2", "--json"])
    out = capsys.readouterr()
    assert code == 2 and out.out == ""
    assert f"{bad}:4:" in out.err and "distance_m" in out.err


def test_set_fixes_a_parameter_for_every_trial(capsys) -> None:
    code = main(["campaign", TWO[1], "--trials", "3", "--jobs", "1", "--json", "--set", "threshold_deg=20"])
    doc = json.loads(capsys.readouterr().out)
    assert code == 0
    (m,) = doc["missions"]
    assert m["first_attempt_rate"] == 0.0 and m["latency_s"]["median"] is None and m["undetected_junctions"] >= 3


def test_progress_bar_goes_to_stderr_only(capsys) -> None:
    from airo_mission.campaign import run_campaign
    from airo_mission.mission.loader import load_mission

    run_campaign([load_mission(TWO[1])], trials=2, seed=0, progress=True)
    out = capsys.readouterr()
    assert out.out == ""
    assert "/2 [" in out.err and "trial/s" in out.err  # tqdm may skip refreshes under 0.1 s


def test_detector_replaces_every_tbranch_detector_and_its_threshold_sweeps(capsys) -> None:
    """``--detector sea_torque`` on the paper's missions, swept over ``threshold_sigma``.

    A threshold no approach reaches leaves every junction missed; a low one
    detects on the first attempt most of the time: the sweep really changes
    the detector that runs.
    """
    code = main([
        "campaign", TWO[0], "--trials", "6", "--jobs", "1", "--json",
        "--detector", "sea_torque", "--sweep", "threshold_sigma=3.5,60",
    ])
    out = capsys.readouterr()
    assert code == 0, out.err
    doc = json.loads(out.out)
    assert doc["sweep"]["name"] == "threshold_sigma" and doc["sweep"]["kind"] == "detector"
    (mission,) = doc["sweep"]["missions"]
    points = {p["value"]: p for p in mission["points"]}
    assert points[60.0]["first_attempt_rate"] == 0.0 and points[60.0]["undetected_junctions"] > 0
    assert points[3.5]["mission_success_rate"] == 1.0 and points[3.5]["undetected_junctions"] == 0
