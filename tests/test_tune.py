"""``airo-mission tune``: the search space, paired seeds, determinism, the tuned file, the constraint, errors."""

from __future__ import annotations

import json
import math
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from airo_mission.campaign.executors import InlineExecutor, ProcessExecutor
from airo_mission.campaign.seeds import trial_seeds
from airo_mission.cli import main
from airo_mission.errors import ConfigError
from airo_mission.mission.loader import check_file, load_mission
from airo_mission.mission.model import TBranchParams
from airo_mission.tune.objective import Score, rank_key
from airo_mission.tune.search import (
    InvalidCandidate,
    baseline_setting,
    candidate_mission,
    run_tuning,
)
from airo_mission.tune.space import (
    SPACE,
    Dimension,
    active_dimensions,
    limits_of,
    omega_max_rad_s,
    suggest_setting,
)
from airo_mission.tune.writer import tuned_text

MISSIONS = Path(__file__).resolve().parent.parent / "missions"
COURSE_D = MISSIONS / "course-D.yaml"
NEW_FIELDS = {"approach_speed_mps", "arm_window_m", "false_trigger_budget"}
THRESHOLDS = {"moving_average.threshold_deg", "cusum.threshold_sigma", "sea_torque.threshold_sigma"}


def _tiny(loaded, seed: int = 3, executor=None, **kw):
    return run_tuning(loaded, n_candidates=kw.pop("n_candidates", 3), trials=kw.pop("trials", 6), seed=seed,
                      executor=executor or InlineExecutor(), **kw)


# ---------------------------------------------------------------- the space


def test_optional_fields_are_searched_only_when_the_model_has_them() -> None:
    assert {d.requires_field for d in SPACE if d.requires_field} == NEW_FIELDS
    today = set(TBranchParams.model_fields)
    names = {d.name for d in active_dimensions(today)}
    assert names.isdisjoint(NEW_FIELDS - today)  # absent fields are filtered out, present ones searched
    assert {"detector", "torque_nm", "alpha_deg", "beta_deg", "omega_rad_s", "speed_mps", "backoff_m",
            "search_m"} <= names
    assert {"arm_window_m", "approach_speed_mps"} & today <= names
    before = today - NEW_FIELDS  # the model before the map-aware fields
    assert {d.name for d in active_dimensions(before)}.isdisjoint(NEW_FIELDS)
    with_window = {d.name for d in active_dimensions(before | {"arm_window_m", "approach_speed_mps"})}
    assert {"arm_window_m", "approach_speed_mps"} <= with_window and THRESHOLDS <= with_window
    today = before
    # a false-trigger budget is searched instead of the thresholds of the detectors that can price it
    fields = today | {"false_trigger_budget", "arm_window_m"}
    dims = active_dimensions(fields, budget_capable=("moving_average", "sea_torque"))
    with_budget = {d.name for d in dims}
    assert "false_trigger_budget" in with_budget and with_budget & THRESHOLDS == {"cusum.threshold_sigma"}
    budget = next(d for d in dims if d.name == "false_trigger_budget")
    assert budget.only_detectors == ("moving_average", "sea_torque")
    limits = limits_of(load_mission(COURSE_D))
    for detector, has_budget in (("moving_average", True), ("cusum", False), ("sea_torque", True)):
        def pick(name, kind, low, high, step, choices, detector=detector):
            return detector if kind == "choice" else low

        setting = suggest_setting(pick, limits, dims)
        assert ("false_trigger_budget" in setting) == has_budget, setting
        assert ("cusum.threshold_sigma" in setting) == (detector == "cusum")
        assert "arm_window_m" in setting  # the budget and the approach speed need the window: always searched
    # no detector can price a budget: the budget is not searched and every threshold is
    none = {d.name for d in active_dimensions(fields, budget_capable=())}
    assert "false_trigger_budget" not in none and THRESHOLDS <= none


@pytest.mark.parametrize("end", ["low", "high"])
def test_every_corner_of_the_space_is_a_mission_within_the_robots_limits(end: str) -> None:
    loaded = load_mission(COURSE_D)
    limits = limits_of(loaded)
    dims = active_dimensions()
    for detector in ("moving_average", "cusum", "sea_torque"):
        def pick(name, kind, low, high, step, choices, detector=detector):
            return detector if kind == "choice" else (low if end == "low" else high)

        setting = suggest_setting(pick, limits, dims)
        assert setting["detector"] == detector
        priced = next((d.only_detectors for d in dims if d.name == "false_trigger_budget"), ())
        own = f"{detector}.threshold_{'deg' if detector == 'moving_average' else 'sigma'}"
        assert [k for k in setting if k in THRESHOLDS] == ([] if detector in priced else [own])
        assert ("false_trigger_budget" in setting) == (detector in priced)
        assert 0 < setting["speed_mps"] <= loaded.robot.max_speed_mps
        assert setting["torque_nm"] < 0 and abs(setting["torque_nm"]) < limits.traverse_torque_nm
        assert math.radians(setting["alpha_deg"]) * setting["omega_rad_s"] <= loaded.robot.joint_speed_rad_s
        if end == "high":  # the fastest bend the joint can follow, to the 0.01 grid
            assert setting["omega_rad_s"] > omega_max_rad_s(setting["alpha_deg"], limits) - 0.011
        if end == "low":  # α 20°, β 0°: a bend of 20° cannot take the head through the turn (issue 28 item 5)
            with pytest.raises(InvalidCandidate, match="front wheel pair needs to enter the exit leg"):
                candidate_mission(loaded, setting, dims)
            continue
        mission, _ = candidate_mission(loaded, setting, dims)  # the loader (limits included) accepts it
        tb = mission.mission.steps[1].tbranch
        assert next(iter(tb.detector)) == detector and tb.trajectory.alpha_deg == setting["alpha_deg"]
        assert tb.search_m == setting["search_m"] == 1.5  # the approach's reach is searched too (issue 26)


# ---------------------------------------------------------------- the tuned file


def test_the_tuned_mission_validates_and_differs_only_in_searched_keys(tmp_path: Path) -> None:
    loaded = load_mission(COURSE_D)
    dims = active_dimensions()
    setting = {"detector": "cusum", "cusum.threshold_sigma": 4.2, "torque_nm": -1.25, "alpha_deg": 40.0,
               "beta_deg": 15.0, "omega_rad_s": 1.9, "speed_mps": 0.035, "backoff_m": 0.3}
    text, changes, _ = tuned_text(loaded, setting, dims, header=["airo-mission tune: a test header"])
    out = tmp_path / "course-D.tuned.yaml"
    out.write_text(text)
    assert check_file(out) == []
    assert main(["validate", str(out)]) == 0
    before, after = yaml.safe_load(COURSE_D.read_text()), yaml.safe_load(text)
    tb_before, tb_after = before["steps"][1].pop("tbranch"), after["steps"][1].pop("tbranch")
    # τ3d is the mission's control torque (the simulator's pressing force follows it)
    assert after.pop("control") == {"torque_nm": -1.25, "speed_mps": 0.05}
    assert before.pop("control") == {"torque_nm": -1.0, "speed_mps": 0.05}
    assert before == after  # nothing else outside the T-branch step changed
    assert tb_after["detector"] == {"cusum": {"threshold_sigma": 4.2}}
    assert tb_after["trajectory"] == {"alpha_deg": 40.0, "beta_deg": 15, "omega_rad_s": 1.9}
    assert (tb_after["speed_mps"], tb_after["retry"]) == (0.035, {"attempts": 5, "backoff_m": 0.3})
    assert set(tb_after) - set(tb_before) == {"speed_mps"}
    # beta_deg was already 15: not a change, not commented
    assert {(c.step_index, c.key) for c in changes} == {
        (None, "control.torque_nm"), (1, "detector"), (1, "detector.cusum.threshold_sigma"),
        (1, "trajectory.alpha_deg"), (1, "trajectory.omega_rad_s"), (1, "speed_mps"), (1, "retry.backoff_m")}
    assert re.search(r"omega_rad_s: 1\.9 +# tune: was 1\.6\n", text)
    assert "torque_nm: -1.25  # tune: was -1\n" in text
    assert "speed_mps: 0.035  # tune: was 0.05 (inherited)" in text
    assert "# airo-mission tune: a test header" in text
    assert text.startswith(COURSE_D.read_text().split("control:")[0])  # the header comments and the rest kept
    assert "safety: {max_joint_torque_nm: 3.76, sensor_timeout_s: 0.2}\n" in text


def test_a_step_that_sets_its_own_torque_follows_the_tuned_one(tmp_path: Path) -> None:
    own = tmp_path / "own.yaml"
    own.write_text(COURSE_D.read_text().replace("      exit: branch\n", "      exit: branch\n      torque_nm: -0.8\n"))
    loaded = load_mission(own)
    text, changes, _ = tuned_text(loaded, {"torque_nm": -1.5}, active_dimensions())
    tb = yaml.safe_load(text)["steps"][1]["tbranch"]
    assert tb["torque_nm"] == -1.5 and yaml.safe_load(text)["control"]["torque_nm"] == -1.5
    assert [(c.step_index, c.old) for c in changes] == [(None, -1.0), (1, -0.8)]


def test_a_key_only_some_detectors_take_is_removed_when_the_tuner_picks_another_detector(tmp_path: Path) -> None:
    # as a false-trigger budget is for a detector that cannot price one (here on a stand-in key, search_m)
    own = tmp_path / "own.yaml"
    own.write_text(COURSE_D.read_text().replace("      exit: branch\n", "      exit: branch\n      search_m: 0.6\n"))
    loaded = load_mission(own)
    dims = (*active_dimensions(), Dimension("search_m", ("search_m",), "float", "stand-in", 0.1, 1.0, 0.1,
                                            only_detectors=("moving_average",)))
    text, changes, notes = tuned_text(loaded, {"detector": "cusum", "cusum.threshold_sigma": 4.0}, dims)
    assert "search_m" not in yaml.safe_load(text)["steps"][1]["tbranch"]
    assert (1, "search_m", 0.6, None) in [(c.step_index, c.key, c.old, c.new) for c in changes]
    assert any("search_m removed" in n for n in notes)
    kept, _, _ = tuned_text(loaded, {"detector": "moving_average"}, dims)
    assert yaml.safe_load(kept)["steps"][1]["tbranch"]["search_m"] == 0.6


GAS_MAIN = MISSIONS / "gas-main.yaml"
GAS_MAIN_STRAIGHT = "  - tbranch: {exit: main}\n"  # its two tees passed straight along the main line (steps 1, 3)


def _steps_before_the_turn(text: str) -> str:
    """The ``steps:`` text up to the turning tee's step (and the tuner's comment block above it)."""
    steps = text.split("\nsteps:\n", 1)[1]
    return re.split(r"\n  # airo-mission tune|\n  - tbranch:\n      exit: branch", steps, maxsplit=1)[0]


def test_a_tee_passed_straight_keeps_its_text_and_only_the_turn_is_tuned(tmp_path: Path) -> None:
    """gas-main passes two tees straight, then turns: the searched settings go into the turn's step only."""
    loaded = load_mission(GAS_MAIN)
    original = GAS_MAIN.read_text(encoding="utf-8")
    assert original.count(GAS_MAIN_STRAIGHT) == 2
    setting = {"detector": "cusum", "cusum.threshold_sigma": 4.2, "torque_nm": -1.25, "alpha_deg": 40.0,
               "beta_deg": 12.0, "omega_rad_s": 1.9, "speed_mps": 0.035, "backoff_m": 0.3, "search_m": 0.6}
    for header in ((), ("airo-mission tune: a test header",)):
        text, changes, _ = tuned_text(loaded, setting, active_dimensions(), header=header)
        assert {c.step_index for c in changes} == {None, 5}  # the mission's τ3d and the turning step
        assert _steps_before_the_turn(text) == _steps_before_the_turn(original)  # byte for byte
        assert text.count(GAS_MAIN_STRAIGHT) == 2
        steps = yaml.safe_load(text)["steps"]
        assert steps[1] == steps[3] == {"tbranch": {"exit": "main"}}
        turn = steps[5]["tbranch"]
        assert turn["trajectory"] == {"alpha_deg": 40.0, "beta_deg": 12.0, "omega_rad_s": 1.9}
        assert turn["detector"] == {"cusum": {"threshold_sigma": 4.2}} and turn["search_m"] == 0.6
        if header:  # the comment block stands above the first step the tuner wrote into
            assert "  # airo-mission tune: a test header\n  - tbranch:\n      exit: branch\n" in text
    # the command, end to end (one candidate, two trials): the file it writes keeps the tees passed straight
    (tmp_path / "pipes").mkdir()
    (tmp_path / "pipes" / "gas-main.yaml").write_text(
        (MISSIONS / "pipes" / "gas-main.yaml").read_text(encoding="utf-8"), encoding="utf-8")
    mission, out = tmp_path / "gas-main.yaml", tmp_path / "gas-main.tuned.yaml"
    mission.write_text(original, encoding="utf-8")
    assert main(["tune", str(mission), "--trials", "2", "--n-candidates", "1", "--no-confirm", "--seed", "1",
                 "--jobs", "1", "-o", str(out), "--json"]) == 0
    written = out.read_text(encoding="utf-8")
    assert check_file(out) == []
    assert _steps_before_the_turn(written) == _steps_before_the_turn(original)


def test_a_mission_whose_tees_are_all_passed_straight_is_refused(tmp_path: Path, capsys) -> None:
    (tmp_path / "pipes").mkdir()
    (tmp_path / "pipes" / "gas-main.yaml").write_text(
        (MISSIONS / "pipes" / "gas-main.yaml").read_text(encoding="utf-8").replace(
            "tee: {entry: main, exit: branch", "tee: {entry: main, exit: main"), encoding="utf-8")
    mission = tmp_path / "gas-main.yaml"
    mission.write_text(GAS_MAIN.read_text(encoding="utf-8").replace("exit: branch", "exit: main"), encoding="utf-8")
    assert check_file(mission) == []
    err = _one_line_error(capsys, ["tune", str(mission), "-o", str(tmp_path / "x.yaml")])
    assert "passes its tee straight" in err and len(err.splitlines()) == 1
    with pytest.raises(ConfigError, match="passes its tee straight"):
        _tiny(load_mission(mission))


@pytest.mark.parametrize("path", sorted(MISSIONS.glob("*.yaml")), ids=lambda p: p.name)
def test_an_unchanged_setting_keeps_the_file_byte_for_byte(path: Path) -> None:
    loaded = load_mission(path)
    if not any(getattr(s, "tbranch", None) for s in loaded.mission.steps):
        pytest.skip("no tbranch step")
    text, changes, _ = tuned_text(loaded, {}, active_dimensions())
    assert changes == [] and text == path.read_text()


# ---------------------------------------------------------------- the search


def test_candidates_share_the_campaign_seeds_and_the_search_is_deterministic() -> None:
    loaded = load_mission(COURSE_D)
    one = _tiny(loaded)
    seeds = tuple(trial_seeds(3, 0, 6))
    assert len(one.candidates) == 4 and [c.number for c in one.candidates] == [0, 1, 2, 3]
    assert all(c.score.seeds == seeds for c in one.candidates)  # paired: trial k has one seed for all
    assert one.confirmation is not None and one.confirmation.seeds == tuple(trial_seeds(4, 0, 6))
    assert len({json.dumps(c.setting, sort_keys=True) for c in one.candidates}) == 4
    with ProcessExecutor(2) as ex:
        two = _tiny(loaded, executor=ex)
    assert [(c.setting, c.score) for c in one.candidates] == [(c.setting, c.score) for c in two.candidates]
    other = _tiny(loaded, seed=4)
    assert [c.setting for c in other.candidates[1:]] != [c.setting for c in one.candidates[1:]]


def _score(first_ok: int, completed: int, time_s: float = 20.0) -> Score:
    return Score(first_ok, 100, completed, 100, time_s, (time_s - 1, time_s + 1), 1.2)


def test_the_constraint_comes_before_the_first_attempt_rate() -> None:
    feasible, better_but_unsafe = _score(80, 99), _score(95, 98)
    assert feasible.feasible(0.99) and not better_but_unsafe.feasible(0.99)
    ranked = sorted([(better_but_unsafe, 1), (feasible, 2)], key=lambda x: rank_key(x[0], 0.99, x[1]))
    assert ranked[0][0] is feasible
    # among feasible ones the first-attempt rate, then the shorter junction time, then the earlier one
    assert rank_key(_score(90, 100), 0.99, 5) < rank_key(_score(80, 100), 0.99, 1)
    assert rank_key(_score(90, 100, 15.0), 0.99, 5) < rank_key(_score(90, 100, 20.0), 0.99, 1)
    assert rank_key(_score(90, 100), 0.99, 1) < rank_key(_score(90, 100), 0.99, 5)
    # among infeasible ones, the closest to the floor
    assert rank_key(_score(10, 90), 0.99, 2) < rank_key(_score(60, 50), 0.99, 1)


def test_the_best_candidate_meets_the_floor_when_any_does() -> None:
    result = _tiny(load_mission(COURSE_D), n_candidates=4, min_success=0.9)
    feasible = [c for c in result.candidates if c.score.feasible(0.9)]
    assert feasible, "the mission as written completes on course D: candidate 0 is feasible"
    best = result.best
    assert best in feasible
    assert best.score.first_attempt_rate == max(c.score.first_attempt_rate for c in feasible)


def test_a_setting_the_mission_model_refuses_is_scored_as_a_failure_and_the_search_goes_on() -> None:
    too_far = Dimension("search_m", ("search_m",), "float", "a bound the model refuses", 200.0, 300.0, 1.0)
    result = _tiny(load_mission(COURSE_D), n_candidates=2, trials=2, dims=(too_far,), confirm=False)
    assert [c.number for c in result.candidates] == [0, 1, 2]
    for c in result.candidates[1:]:
        assert c.error is not None and "search_m" in c.error and c.score.trials_n == 0
    assert result.best is not None and result.best.number == 0


def test_the_budget_stops_the_search() -> None:
    ticks = iter(range(0, 10_000, 10))  # every look at the clock: 10 s later
    result = _tiny(load_mission(COURSE_D), n_candidates=50, trials=2, budget_s=60.0, confirm=False,
                   clock=lambda: float(next(ticks)))
    assert result.stopped_by == "budget" and 1 <= len(result.candidates) < 10


# ---------------------------------------------------------------- the command


def test_the_command_writes_the_tuned_mission_report_and_json(tmp_path: Path, capsys) -> None:
    out, report = tmp_path / "d.tuned.yaml", tmp_path / "d.report.json"
    args = ["tune", str(COURSE_D), "--trials", "6", "--n-candidates", "3", "--seed", "2", "--jobs", "1",
            "-o", str(out), "--report", str(report), "--json"]
    assert main(args) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["stopped_by"] == "n_candidates" and doc["candidates_run"] == 4 and not doc["partial"]
    assert doc["outputs"] == {"mission": str(out), "report": str(report), "plot": str(tmp_path / "d.report.png")}
    assert json.loads(report.read_text())["candidates"] == doc["candidates"]
    assert (tmp_path / "d.report.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert check_file(out) == []
    best = doc["best"]
    lo, hi = best["first_attempt_ci"]
    assert lo <= best["first_attempt_rate"] <= hi
    assert f"first attempts {best['first_attempt_rate']:.3f}" in out.read_text()
    first = out.read_text()
    out2 = tmp_path / "again.yaml"
    assert main([*args[:-5], "-o", str(out2), "--report", str(tmp_path / "again.md")]) == 0
    capsys.readouterr()
    assert out2.read_text() == first  # same seed, same tuned mission
    md = (tmp_path / "again.md").read_text()
    assert "| # | first attempt | 95% CI |" in md and md.count("\n| ") >= 5
    # per junction (issue 26 item 2): the mission as written and the best, causes of every failed attempt
    assert "## Per junction, candidate 0 (as written)" in md and "| step 1 branch at 0.50 m |" in md
    (row,) = doc["baseline"]["tbranch_steps"]
    assert sum(row["attempt_causes"].values()) == row["failed_attempts"]
    assert doc["baseline"]["first_attempt"] == [round(row["first_attempt_rate"] * row["trials"]), row["trials"]]


def _one_line_error(capsys, args: list[str]) -> str:
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) >= 1 and "Traceback" not in err
    return err


def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, capsys) -> None:
    no_tee = MISSIONS / "survey.yaml"
    if any(getattr(s, "tbranch", None) for s in load_mission(no_tee).mission.steps):  # pragma: no cover
        pytest.skip("survey.yaml has a tbranch step")
    err = _one_line_error(capsys, ["tune", str(no_tee), "-o", str(tmp_path / "x.yaml")])
    assert "no tbranch step" in err and len(err.splitlines()) == 1
    bad = tmp_path / "bad.yaml"
    bad.write_text(COURSE_D.read_text().replace("alpha_deg: 35", "alpha_deg: -35"))
    assert "alpha_deg" in _one_line_error(capsys, ["tune", str(bad)])
    for extra, needle in (
        (["--trials", "0"], "--trials"),
        (["--n-candidates", "0"], "--n-candidates"),
        (["--budget-s", "-1"], "--budget-s"),
        (["--min-success", "1.5"], "--min-success"),
        (["--seed", "-1"], "--seed"),
        (["-o", str(tmp_path / "t.txt")], ".yaml"),
        (["-o", str(tmp_path / "no" / "t.yaml")], "does not exist"),
        (["--report", str(tmp_path / "r.csv")], ".md or .json"),
        (["-o", str(COURSE_D)], "the mission being tuned"),
    ):
        err = _one_line_error(capsys, ["tune", str(COURSE_D), *extra])
        assert needle in err and len(err.splitlines()) == 1, (extra, err)
    assert not list(tmp_path.glob("*.tuned.yaml"))


def test_ctrl_c_keeps_the_best_finished_candidate(tmp_path: Path) -> None:
    mission = tmp_path / "course-D.yaml"
    mission.write_text(COURSE_D.read_text())
    proc = subprocess.Popen(
        [sys.executable, "-m", "airo_mission.cli", "tune", str(mission), "--trials", "20", "--n-candidates", "500",
         "--jobs", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
    )
    assert proc.stderr is not None
    seen = []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        seen.append(line)
        if line.startswith("tune: #2:"):
            break
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, "".join(seen) + err
    assert "interrupted after" in err and "best finished candidate written" in err
    tuned = tmp_path / "course-D.tuned.yaml"
    assert check_file(tuned) == []
    assert "stopped by interrupted" in tuned.read_text()
    assert (tmp_path / "course-D.tuned.report.md").exists()
    assert not list(tmp_path.glob(".*.tmp"))  # atomic writes leave no temporary file


def test_the_baseline_is_the_first_branch_turn_not_a_tee_passed_straight(tmp_path: Path) -> None:
    """long-main passes two tees straight before its branch: the setting as written is the branch's."""
    text = (MISSIONS / "long-main.yaml").read_text(encoding="utf-8").replace(
        "alpha_deg: 35, beta_deg: 15, omega_rad_s: 1.6", "alpha_deg: 40, beta_deg: 12, omega_rad_s: 1.2")
    (tmp_path / "pipes").mkdir()
    (tmp_path / "pipes" / "long-main.yaml").write_text(
        (MISSIONS / "pipes" / "long-main.yaml").read_text(encoding="utf-8"), encoding="utf-8")
    (tmp_path / "m.yaml").write_text(text, encoding="utf-8")
    loaded = load_mission(tmp_path / "m.yaml")
    setting = baseline_setting(loaded, active_dimensions())
    assert (setting["alpha_deg"], setting["beta_deg"], setting["omega_rad_s"]) == (40, 12, 1.2)
    assert setting["search_m"] == 0.5 and setting["detector"] == "moving_average"

