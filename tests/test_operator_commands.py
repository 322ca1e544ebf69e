"""Operator commands on the real simulator: hold/resume, switch, retry, skip, jog, abort, brake, confirmations.

Scripts are applied at the first tick at or after their time, so every run
here is deterministic; a refused command must change nothing (its run's
telemetry is byte-identical to the run without it).
"""

from __future__ import annotations

import threading
from pathlib import Path
from typing import Any

import pytest

from airo_mission.backends.base import Mode
from airo_mission.engine.operator import MAX_JOG_M, parse_command
from airo_mission.engine.operator_script import load_operator_script
from airo_mission.engine.session import RunResult, Session, execute
from airo_mission.errors import ConfigError, MissionFileError
from airo_mission.mission.loader import load_mission
from airo_mission.telemetry.rows import COLUMNS, without_run_columns
from tests.mission_templates import COURSE_D

ROOT = Path(__file__).resolve().parent.parent
I_T, I_STATE, I_MODE = COLUMNS.index("t_s"), COLUMNS.index("state"), COLUMNS.index("mode")
I_ODO, I_V, I_TAU3D = COLUMNS.index("odometry_m"), COLUMNS.index("speed_mps"), COLUMNS.index("tau3d_nm")


def _mission(tmp_path: Path, *, threshold: float = 1.0, attempts: int = 5, extra: str = "") -> Path:
    text = COURSE_D.format(name="d", sim="{seed: 1}", on_abort="stop", threshold=threshold, attempts=attempts)
    path = tmp_path / "d.yaml"
    path.write_text(text.replace("steps:\n", extra + "steps:\n", 1) if extra else text)
    return path


def _script(tmp_path: Path, text: str, name: str = "ops.yaml") -> Any:
    path = tmp_path / name
    path.write_text(text)
    return load_operator_script(path)


def _run(mission: Path, script: Any = None, **kw: Any) -> RunResult:
    return execute(load_mission(mission), record=False, operator_script=script, **kw)


def _rows(result: RunResult) -> list[list[str]]:
    return [line.rstrip("\n").split(",") for line in result.telemetry_lines[1:]]


def _ops(result: RunResult) -> list[dict[str, Any]]:
    return [e for e in result.events if e["event"] == "operator_command"]


def test_a_5_s_hold_in_the_approach_stops_the_wheels_and_the_mission_completes(tmp_path: Path) -> None:
    script = _script(tmp_path, "- {at_s: 7.0, command: hold}\n- {at_s: 12.0, command: resume}\n")
    result = _run(_mission(tmp_path), script)
    assert result.summary["result"] == "completed"
    ops = _ops(result)
    assert [(e["command"], e["source"], e["accepted"]) for e in ops] == [("hold", "script", True),
                                                                          ("resume", "script", True)]
    rows = _rows(result)
    t_hold, t_resume = ops[0]["t_s"], ops[1]["t_s"]
    assert t_resume - t_hold == pytest.approx(5.0)
    held = [r for r in rows if t_hold <= float(r[I_T]) < t_resume]
    assert len(held) == 100 and {r[I_STATE] for r in held} == {"step1_approach"}
    # the wheels stop (the speed measured lags the command by one tick) and the robot stays where it is
    assert {r[I_V] for r in held[1:]} == {"0.0000"}
    assert len({r[I_ODO] for r in held[1:]}) == 1
    # the joint keeps pressing: torque control at the mission's τ3d, as at an inspection stop
    assert {(r[I_MODE], r[I_TAU3D]) for r in held} == {("TORQUE", "-1.0000")}
    ended = next(e for e in result.events if e["event"] == "hold_ended")
    assert ended["held_s"] == pytest.approx(5.0)


def test_a_hold_does_not_trip_the_stall_check_or_the_timers(tmp_path: Path) -> None:
    # 30 s held in the approach: far past the 1 s stall window and the 10 s attempt timeout
    script = _script(tmp_path, "- {at_s: 6.0, command: hold}\n- {at_s: 36.0, command: resume}\n")
    result = _run(_mission(tmp_path), script)
    assert result.summary["result"] == "completed"
    assert not any(e["event"] in ("approach_stalled", "attempt_timeout") for e in result.events)


def test_switch_makes_an_undetectable_junction_pass_on_the_first_attempt(tmp_path: Path) -> None:
    mission = _mission(tmp_path, threshold=5.0, attempts=2)
    without = _run(mission)
    assert without.summary["result"] == "aborted"  # the detector cannot trigger at 5°
    script = _script(tmp_path, "- {at_m: 0.50, command: switch}\n")
    result = _run(mission, script)
    step = result.summary["steps"][1]
    assert result.summary["result"] == "completed" and step["attempts"] == 1
    assert [d["detector"] for d in step["detections"]] == ["operator"]
    assert step["detections"][0]["distance_m"] >= 0.50


def test_a_refused_command_is_recorded_and_changes_nothing(tmp_path: Path) -> None:
    mission = _mission(tmp_path)
    plain = _run(mission)
    script = _script(tmp_path, "- {at_s: 6.0, command: jog, args: {distance_m: 0.1}}\n"
                               "- {at_s: 6.5, command: resume}\n- {at_s: 7.0, command: skip}\n")
    result = _run(mission, script)
    ops = _ops(result)
    assert [e["accepted"] for e in ops] == [False, False, False]
    assert ops[0]["reason"] == "jog only while held (hold first)"
    assert ops[1]["reason"] == "not held"
    assert "does not allow skipping a tbranch step" in ops[2]["reason"]
    assert without_run_columns(result.telemetry_lines) == without_run_columns(plain.telemetry_lines)  # byte-identical telemetry


def test_hold_in_a_traverse_is_refused(tmp_path: Path) -> None:
    first = _run(_mission(tmp_path))
    # the last attempt's traverse (the one that passes): earlier ones may end in a jam within 0.5 s
    rows = _rows(first)
    starts = [float(b[I_T]) for a, b in zip(rows, rows[1:], strict=False)
              if b[I_STATE] == "step1_traverse" and a[I_STATE] != "step1_traverse"]
    t_traverse = starts[-1]
    script = _script(tmp_path, f"- {{at_s: {t_traverse - 0.05 + 0.5:.2f}, command: hold}}\n")
    result = _run(_mission(tmp_path), script)
    (op,) = _ops(result)
    assert not op["accepted"] and "traverse" in op["reason"]
    assert result.summary["result"] == "completed"


def test_retry_starts_the_next_attempt_and_is_refused_when_none_are_left(tmp_path: Path) -> None:
    script = _script(tmp_path, "- {at_s: 6.0, command: retry}\n- {at_s: 20.0, command: retry}\n")
    result = _run(_mission(tmp_path, attempts=2), script)
    ops = _ops(result)
    assert ops[0]["accepted"] and result.summary["steps"][1]["attempts"] == 2
    retry = next(e for e in result.events if e["event"] == "retry")
    assert retry["failed_attempt"] == 1 and "retry by the operator (script)" in retry["reason"]
    second = ops[1]
    assert second["accepted"] is False and "no attempts left" in second["reason"]


def test_jog_moves_within_the_pipe_while_held_and_not_behind_the_entry(tmp_path: Path) -> None:
    script = _script(tmp_path, "- {at_s: 2.0, command: hold}\n- {at_s: 2.5, command: jog, args: {distance_m: -0.2}}\n"
                               "- {at_s: 3.0, command: jog, args: {distance_m: -0.03}}\n"
                               "- {at_s: 6.0, command: resume}\n")
    result = _run(_mission(tmp_path), script)
    ops = _ops(result)
    assert not ops[1]["accepted"] and "leave the pipe" in ops[1]["reason"]
    assert ops[2]["accepted"]
    jog = next(e for e in result.events if e["event"] == "jog_ended")
    assert jog["arrived"] and jog["distance_m"] == pytest.approx(ops[2]["distance_m"] - 0.03, abs=0.003)
    assert result.summary["result"] == "completed"


def test_skip_ends_an_inspection_stop_where_the_mission_allows_it(tmp_path: Path) -> None:
    mission = ROOT / "missions" / "inspection-route.yaml"
    first = execute(load_mission(mission), record=False)
    t0 = next(e["t_s"] for e in first.events if e["event"] == "inspection_started")
    script = _script(tmp_path, f"- {{at_s: {t0 + 0.5:.2f}, command: skip}}\n")
    result = execute(load_mission(mission), record=False, operator_script=script)
    skipped = [s for s in result.summary["steps"] if s["result"] == "skipped"]
    assert len(skipped) == 1 and skipped[0]["kind"] == "inspect" and "skipped by the operator" in skipped[0]["reason"]
    assert result.summary["result"] == "completed"
    assert result.summary["sim_time_s"] < first.summary["sim_time_s"]


def test_abort_follows_on_abort_and_brake_stops_now(tmp_path: Path) -> None:
    mission = _mission(tmp_path)
    aborted = _run(mission, _script(tmp_path, "- {at_s: 3.0, command: abort}\n"))
    assert aborted.summary["result"] == "aborted" and aborted.exit_code == 1
    assert "aborted by the operator (script)" in aborted.summary["reason"]
    braked = _run(mission, _script(tmp_path, "- {at_s: 3.0, command: brake}\n", "b.yaml"))
    assert braked.summary["result"] == "aborted" and braked.exit_code == 1
    assert braked.summary["reason"].startswith("operator_brake")
    # the brake ends the run in the tick it is taken: no row after it
    assert float(_rows(braked)[-1][I_T]) < 3.05 + 1e-9


def test_a_confirmation_holds_the_retry_until_resume(tmp_path: Path) -> None:
    extra = "operator: {confirm: [retry], max_hold_s: 60}\n"
    mission = _mission(tmp_path, threshold=5.0, attempts=2, extra=extra)
    nobody = _run(mission)
    assert nobody.summary["result"] == "aborted" and nobody.summary["reason"].startswith("hold_timeout")
    hold = next(e for e in nobody.events if e["event"] == "hold_started")
    assert hold["reason"].startswith("awaiting confirmation: retry")
    t_hold = hold["t_s"]
    script = _script(tmp_path, f"- {{at_s: {t_hold - 0.05 + 3.0:.2f}, command: resume}}\n")
    confirmed = _run(mission, script)
    assert _ops(confirmed)[0]["accepted"]
    assert confirmed.summary["steps"][1]["attempts"] == 2  # the retry went on after the resume


def test_confirm_never_holds_the_switch(tmp_path: Path) -> None:
    with pytest.raises(MissionFileError, match="never held for confirmation"):
        load_mission(_mission(tmp_path, extra="operator: {confirm: [switch]}\n"))


def test_session_command_from_another_thread_is_decided_at_the_next_tick(tmp_path: Path) -> None:
    session = Session(load_mission(_mission(tmp_path)), record=False)
    runner = session.build()
    runner.start()
    for _ in range(10):
        runner.tick()
    results = []
    t = threading.Thread(target=lambda: results.append(session.command("hold", source="console")))
    t.start()
    t.join()
    future = results[0]
    assert not future.done()  # decided by the runner, not by the caller's thread
    runner.tick()
    assert future.result(timeout=1).accepted and runner.state.held
    runner.tick()
    assert runner.last_command is not None and runner.last_command.wheel_speed_mps == 0.0
    assert runner.last_command.mode is Mode.TORQUE
    refused = session.command("jog", {"distance_m": -0.3})  # behind the entry: 0.025 m in
    runner.tick()
    decision = refused.result(timeout=1)
    assert not decision.accepted and "leave the pipe" in decision.reason
    runner.close()


@pytest.mark.parametrize(
    ("name", "args", "message"),
    [
        ("fly", None, "unknown operator command 'fly'"),
        ("jog", {"distance_m": 0}, "non-zero"),
        ("jog", {"distance_m": MAX_JOG_M + 0.1}, "over the"),
        ("jog", {"distance_m": float("nan")}, "non-zero number"),
        ("jog", {"distance_m": True}, "non-zero number"),
        ("hold", {"x": 1}, "takes none"),
        ("note", {"text": ""}, "non-empty"),
        ("note", {"text": "x" * 501}, "at most 500"),
    ],
)
def test_malformed_commands_are_refused_before_they_are_queued(name: str, args: Any, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_command(name, args)


def test_operator_script_errors_name_file_line_and_column(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text("- {at_s: 1.0, command: hold}\n- {at_s: 2.0, at_m: 0.3, command: resume}\n"
                    "- {at_s: 3.0, command: dance}\n- {at_s: -1, command: hold}\n")
    with pytest.raises(MissionFileError) as err:
        load_operator_script(path)
    text = str(err.value)
    assert f"{path}:2:" in text and "exactly one of at_s" in text
    assert f"{path}:4:" in text
    path.write_text("hold: 1\n")
    with pytest.raises(MissionFileError, match="is a list, found a mapping"):
        load_operator_script(path)
