"""Replaying a recorded CAN run with another detector gives that detector's events.

One short real-time run of course A over the SIL CAN link (the emulator on
python-can's virtual bus, ~9 s) is recorded with the paper's detector; the
``airo-mission replay LOG --mission FILE --detector NAME[:k=v,...]`` command
then re-runs the recorded frames through the state machine with the new
detectors, and their own detection records and events must appear, near the
recorded contact loss.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from can_helpers import run_sil, write_mission

from airo_mission.cli import main

pytestmark = pytest.mark.slow

MISSION = """\
version: 1
name: course-A-replay
pipe: courses/A
backend:
  can: {interface: virtual}
control: {torque_nm: -1.0, speed_mps: 0.08}
safety: {sensor_timeout_s: 0.2}
steps:
  - straight: {distance_m: 0.15}
  - tbranch:
      exit: main
      trajectory: {alpha_deg: 35, beta_deg: 15, omega_rad_s: 2.3}
      detector: {moving_average: {threshold_deg: 1.0, min_samples: 10}}
      settle_m: 0.02
"""


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    root = tmp_path_factory.mktemp("replay-detectors")
    loaded = write_mission(root, MISSION)
    live, _ = run_sil(loaded, root / "run", seed=1)
    assert live.result == "completed", live.summary.get("reason")
    first = live.summary["steps"][1]["detections"][0]
    return {"root": root, "run": live.run_dir, "mission": str(root / "mission.yaml"), "first": first}


def _replay(recorded: dict[str, object], spec: str, out: Path, capsys: pytest.CaptureFixture[str]) -> dict:
    code = main(["replay", str(recorded["run"]), "--mission", str(recorded["mission"]), "--detector", spec,
                 "--out", str(out), "--json"])
    doc = json.loads(capsys.readouterr().out)
    doc["_exit"] = code
    return doc


@pytest.mark.parametrize("spec, name", [("sea_torque", "sea_torque"), ("cusum:threshold_sigma=3.5", "cusum")])
def test_replay_with_another_detector_gives_its_events(
    recorded: dict[str, object], spec: str, name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    doc = _replay(recorded, spec, tmp_path / name, capsys)
    # the recorded frames do not react to the replay's commands: a later trigger
    # makes the traverse outlast the log (exit 3, "replay log ended"), which is fine
    assert doc["_exit"] in (0, 1, 3)
    dets = [d for s in doc["steps"] for d in s["detections"]]
    assert dets, f"{name} found nothing in the recorded run"
    assert {d["detector"] for d in dets} == {name}
    live = recorded["first"]
    assert isinstance(live, dict)
    # the same junction in the same frames: within a few ticks of the recorded trigger
    assert abs(float(dets[0]["t_s"]) - float(live["t_s"])) <= 0.25 + 1e-9
    events = [json.loads(line) for line in (tmp_path / name / "events.jsonl").read_text().splitlines()]
    armed = [e for e in events if "detector_armed" in json.dumps(e)]
    assert armed and all(e.get("detector") == name for e in armed)
    if name == "cusum":
        assert armed[0]["params"]["threshold_sigma"] == 3.5
    found = [e for e in events if e.get("detector") == name and "statistic" in e]
    assert found and found[0]["statistic"] > 0


def test_replay_with_an_unknown_detector_is_an_input_error(
    recorded: dict[str, object], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["replay", str(recorded["run"]), "--mission", str(recorded["mission"]), "--detector", "sea_torqe"])
    err = capsys.readouterr().err
    assert code == 2
    assert "did you mean 'sea_torque'" in err


def test_a_log_missing_host_commands_in_the_tee_approach_still_finds_the_tee_and_says_so(
    recorded: dict[str, object], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """issue 29 item 3: 4 s without logged host commands are closed from the robot's frames, and reported.

    (The issue's case, an invented 'aborted: backoff_stalled', needs a back-off in the recorded run; the
    mechanism, ticks closed on the log's clock from the robot's frames, is the same and is checked on
    hand-built logs in test_replay_backend.py.)
    """
    from airo_mission.backends.can.framelog import FrameLog, read_frames

    frames = list(read_frames(Path(str(recorded["run"])) / "frames.blf"))
    t0 = frames[0].timestamp
    cut = FrameLog(tmp_path / "frames.blf")
    for msg in frames:
        if msg.is_rx or not 2.0 <= msg.timestamp - t0 < 6.0:
            cut.write(msg)
    cut.close()
    code = main(["replay", str(tmp_path / "frames.blf"), "--mission", str(recorded["mission"]), "--json"])
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert (code, doc["result"]) == (0, "completed"), doc["reason"]
    assert doc["steps"][1]["detections"], "the tee is still found on the robot's frames"
    assert "no host commands logged" in captured.err


BACKOFF_MISSION = """\
version: 1
name: backoff-replay
pipe: courses/A
backend:
  can: {interface: virtual}
control: {torque_nm: -1.0, speed_mps: 0.08}
safety: {sensor_timeout_s: 0.2}
steps:
  - straight: {distance_m: 0.3}
  - tbranch:
      exit: main
      detector: {moving_average: {threshold_deg: 40.0, min_samples: 10}}  # never triggers: a back-off, a retry
      search_m: 0.3
      retry: {attempts: 2, backoff_m: 0.15}
"""


def test_a_log_missing_host_commands_through_a_backoff_does_not_invent_an_abort(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """issue 29 item 3, the issue's case: a log missing 3.5 s of host commands from inside a back-off replayed
    as 'aborted: backoff_stalled' (the engine, still backing off after the hole, saw the robot drive forward in
    the next attempt); on the log's clock it ends as the whole log does."""
    from airo_mission.backends.can.framelog import FrameLog, read_frames

    loaded = write_mission(tmp_path, BACKOFF_MISSION)
    live, _ = run_sil(loaded, tmp_path / "run", seed=1)
    assert live.result == "aborted" and "retries exhausted after 2" in str(live.summary["reason"])
    events = [json.loads(x) for x in (tmp_path / "run" / "events.jsonl").read_text().splitlines()]
    backoff_s = next(e["t_s"] for e in events if e["event"] == "transition" and e["to"] == "step1_backoff")
    frames = list(read_frames(tmp_path / "run" / "frames.blf"))
    t0 = frames[0].timestamp
    cut = FrameLog(tmp_path / "cut.blf")
    for msg in frames:
        if msg.is_rx or not backoff_s + 0.9 <= msg.timestamp - t0 < backoff_s + 4.4:
            cut.write(msg)
    cut.close()
    mission = str(tmp_path / "mission.yaml")
    assert main(["replay", str(tmp_path / "run"), "--mission", mission, "--json"]) == 1
    whole = json.loads(capsys.readouterr().out)
    assert main(["replay", str(tmp_path / "cut.blf"), "--mission", mission, "--json"]) == 1
    captured = capsys.readouterr()
    doc = json.loads(captured.out)
    assert "backoff_stalled" not in doc["reason"]
    assert (doc["result"], doc["reason"]) == (whole["result"], whole["reason"])
    assert "no host commands logged" in captured.err and "closed on the log's clock" in captured.err
