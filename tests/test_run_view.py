"""One fold (engine/view.py ``RunView``): summary, console, terminal view and observations say the same.

- summary.json equals the RunView of events.jsonl (and ``summarize``);
- the console document, the terminal snapshot and the observations table name
  the same faults and stops, and a Ctrl-C is a stop, not a fault;
- the inspection record (issue 26 item 4): every inspect step's ``code`` and
  ``note`` and every live operator note are in observations.csv/json at their
  chainage; a tee is reported where it was detected, beside the map's
  position; a cell that would start a formula is neutralised.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from airo_mission.cli import main
from airo_mission.engine.session import execute
from airo_mission.engine.signals import StopRequest
from airo_mission.engine.view import FAULT_EVENTS, STOP_EVENTS, fold
from airo_mission.mission.loader import load_mission, load_mission_text
from airo_mission.operator.console.fold import ConsoleFold
from airo_mission.operator.snapshot import Snapshot
from airo_mission.telemetry.observations import observation_rows
from airo_mission.telemetry.record import read_events, read_telemetry

ROOT = Path(__file__).resolve().parent.parent
MISSIONS = ROOT / "missions"

ROUTE = (MISSIONS / "inspection-route.yaml").read_text().replace(
    'inspect: {label: "weld 1", dwell_s: 2}',
    'inspect: {label: "=HYPERLINK(\\"x\\")", dwell_s: 2, code: "JN", note: "weld bead, 4 o\'clock"}',
).replace('inspect: {label: "branch line", dwell_s: 2}',
          'inspect: {label: "branch line", dwell_s: 2, code: "DAZ", note: "+deposit on the invert"}')


def _route_file(tmp_path: Path) -> Path:
    (tmp_path / "pipes").mkdir(exist_ok=True)
    (tmp_path / "pipes" / "inspection-route.yaml").write_text((MISSIONS / "pipes" / "inspection-route.yaml").read_text())
    (tmp_path / "route.yaml").write_text(ROUTE)
    return tmp_path / "route.yaml"


def _route(tmp_path: Path, **kw: Any) -> tuple[Path, Any]:
    loaded = load_mission(_route_file(tmp_path))
    out = tmp_path / "run"
    return out, execute(loaded, backend_name="sim", out_dir=out, **kw)


def _csv(run: Path) -> list[dict[str, str]]:
    with open(run / "observations.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_summary_json_is_the_runview_of_events_jsonl(tmp_path: Path) -> None:
    out, result = _route(tmp_path)
    t = read_telemetry(out, columns=("t_s", "odometry_m"))
    last = SimpleNamespace(t_s=t.columns["t_s"][-1], odometry_m=t.columns["odometry_m"][-1])
    view = fold(read_events(out).events, last, rows=len(t))
    live = json.loads((out / "summary.json").read_text())
    doc = view.summary(extra={"wall_time_s": live["wall_time_s"], "overruns": live["overruns"]})
    assert doc == live == result.summary
    assert main(["summarize", str(out), "--json"]) == 0


def test_inspect_codes_and_notes_and_live_notes_are_in_the_record_at_their_chainage(tmp_path: Path) -> None:
    notes = tmp_path / "ops.yaml"
    notes.write_text('- {at_s: 3.0, command: note, args: {text: "@root intrusion at 11 o\'clock"}}\n')
    out = tmp_path / "cli-run"
    assert main(["dry-run", str(_route_file(tmp_path)), "--out", str(out), "--quiet",
                 "--operator-script", str(notes)]) == 0
    events = read_events(out).events
    stops = {e["code"]: e for e in events if e["event"] == "inspection_started"}
    rows = _csv(out)
    inspections = {r["code"]: r for r in rows if r["kind"] == "inspection"}
    assert set(inspections) == {"JN", "DAZ"}
    for code, row in inspections.items():
        assert float(row["distance_m"]) == round(stops[code]["distance_m"], 3)
    assert inspections["JN"]["note"] == "weld bead, 4 o'clock"
    assert inspections["DAZ"]["note"] == "'+deposit on the invert"  # a formula-looking note is neutralised
    assert inspections["JN"]["label"] == "'=HYPERLINK(\"x\")"
    (note,) = [r for r in rows if r["kind"] == "operator" and r["label"] == "note"]
    when = next(e for e in events if e["event"] == "operator_command" and e["command"] == "note")
    assert note["note"] == "'@root intrusion at 11 o'clock" and float(note["distance_m"]) == round(when["distance_m"], 3)
    doc = json.loads((out / "observations.json").read_text())
    codes = {r["code"]: r["note"] for r in doc["rows"] if r["kind"] == "inspection"}
    assert codes == {"JN": "weld bead, 4 o'clock", "DAZ": "+deposit on the invert"}  # JSON keeps the text as is
    assert "code" in doc["columns"] and "note" in doc["columns"]


def test_a_tee_is_where_it_was_detected_beside_the_map(tmp_path: Path) -> None:
    loaded = load_mission(MISSIONS / "gas-main.yaml")
    result = execute(loaded, backend_name="sim", record=False)
    rows = [r for r in observation_rows(loaded, result.events) if r.kind == "tee"]
    triggers = [e for e in result.events if e["event"] == "phase_ended" and e["phase"] == "approach"
                and e["trigger"] == "junction_detected"]
    assert len(rows) == 3 and len(triggers) == 3
    for row, trigger in zip(rows, triggers, strict=True):
        assert row.distance_m == trigger["distance_m"]  # not where the settle ended
        assert row.map_distance_m is not None and abs(row.map_distance_m - row.distance_m) < 0.2
        assert f"detected at {row.distance_m:.2f} m" in row.detail and "by the pipe file" in row.detail
    text = [r for r in csv.DictReader(io.StringIO(_write_rows(rows)))]
    assert text[0]["map_distance_m"] == f"{rows[0].map_distance_m:.3f}"


def _write_rows(rows: list[Any]) -> str:
    from airo_mission.telemetry.observations import rows_to_csv

    return rows_to_csv(rows)


class _StopAfter(StopRequest):
    def __init__(self, n: int) -> None:
        super().__init__()
        self.n = n

    @property
    def requested(self) -> bool:
        self.n -= 1
        if self.n <= 0 and self.signum is None:
            self.signum = 2
        return self.signum is not None


def _same_incidents(events: list[dict[str, Any]], kinds: list[str], loaded: Any) -> tuple[list[str], list[Any]]:
    console, snap = ConsoleFold("m", kinds), Snapshot("m", kinds)
    for e in events:
        console.event(e)
        snap.event(e)
    listed = console.doc({}, read_only=True, live=False)["faults"]
    view = fold(events)
    assert listed == [i.text for i in view.incidents]
    assert snap.fault == (listed[-1] if listed else "")
    rows = [r for r in observation_rows(loaded, events) if r.kind in ("fault", "stop")]
    assert [r.detail for r in rows] == listed
    return listed, rows


def test_console_snapshot_and_observations_name_the_same_faults_and_a_ctrl_c_is_a_stop(tmp_path: Path) -> None:
    loaded = load_mission(MISSIONS / "course-A.yaml")
    result = execute(loaded, backend_name="sim", record=False, stop=_StopAfter(120))
    listed, rows = _same_incidents(result.events, ["straight", "tbranch", "straight"], loaded)
    assert listed and listed[0].startswith("interrupted: sigint")
    assert [r.kind for r in rows] == ["stop"]  # Ctrl-C is not a fault
    assert fold(result.events).faults == []
    text = (MISSIONS / "course-D.yaml").read_text().replace(
        "sim: {seed: 4}", "sim: {seed: 4, faults: [{kind: torque_spike, at_s: 6.0, duration_s: 0.2}]}")
    loaded = load_mission_text(text, str(MISSIONS / "course-D.yaml"))
    assert "torque_spike" in text
    result = execute(loaded, backend_name="sim", record=False)
    listed, rows = _same_incidents(result.events, ["straight", "tbranch", "straight"], loaded)
    assert any(x.startswith("fault: ") for x in listed) and "fault" in [r.kind for r in rows]


def test_one_set_of_fault_kinds() -> None:
    from airo_mission.operator.console import fold as console_fold
    from airo_mission.telemetry import observations

    assert console_fold.FAULT_EVENTS == FAULT_EVENTS | STOP_EVENTS
    assert not hasattr(observations, "_FAULT_EVENTS")
    assert not FAULT_EVENTS & STOP_EVENTS and "interrupted" in STOP_EVENTS


def test_the_mcap_state_channel_is_the_runview_state(tmp_path: Path) -> None:
    """run.mcap's /state is the one fold's state (it was its own fold, telemetry/channels.StateTracker)."""
    from mcap.reader import make_reader

    out, _ = _route(tmp_path)
    with open(out / "run.mcap", "rb") as f:
        states = [json.loads(m.data) for _, ch, m in make_reader(f).iter_messages() if ch.topic == "/state"]
    keys = ("state", "step", "kind", "phase", "attempt", "held", "result")
    view = fold([])
    expected = []
    for e in read_events(out).events:
        before = {k: view.current[k] for k in keys}
        view.event(e)
        now = {k: view.current[k] for k in keys}
        if now != before:
            expected.append(now)
    assert [{k: s[k] for k in keys} for s in states] == expected
    assert states[-1]["result"] == "completed" and states[-1]["state"] == "completed"
