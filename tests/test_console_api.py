"""The console's HTTP API with Starlette's TestClient: every endpoint, every refusal, the binding default."""

from __future__ import annotations

import json
import socket
from pathlib import Path

import pytest
from console_helpers import ROOT, TOKEN, PacedRun
from starlette.testclient import TestClient

from airo_mission.cli import main
from airo_mission.errors import ConfigError
from airo_mission.operator.console.app import create_app
from airo_mission.operator.console.fold import COMMAND_NAMES
from airo_mission.operator.console.server import ConsoleServer, parse_bind

AUTH = {"Authorization": f"Bearer {TOKEN}"}


def _client(run: PacedRun) -> TestClient:
    return TestClient(create_app(run.source, token=TOKEN, allowed_hosts=["testserver"]))


def test_the_page_its_assets_and_the_state_before_the_first_tick() -> None:
    run = PacedRun()
    client = _client(run)
    page = client.get("/")
    assert page.status_code == 200 and "text/html" in page.headers["content-type"]
    assert "default-src 'none'" in page.headers["content-security-policy"]
    assert '<script src="/static/console.js"' in page.text and "http" not in page.text.split("<body>")[0].replace(
        'name="viewport"', "")  # nothing from another origin
    assert client.get("/static/console.js").status_code == 200
    assert client.get("/static/console.css").headers["content-type"].startswith("text/css")
    assert client.get("/static/..%2Fapp.py").status_code == 404
    state = client.get("/api/state").json()
    assert state["mission"] == "course-A" and state["live"] and not state["read_only"]
    assert set(state["availability"]) == set(COMMAND_NAMES)
    assert all(reason for reason in state["availability"].values())  # nothing allowed before the first tick
    graph = client.get("/api/graph").json()
    assert [s["name"] for s in graph["states"]][:2] == ["idle", "step0"]
    assert graph["mermaid"].startswith("---") or "stateDiagram-v2" in graph["mermaid"]
    assert any(t["to"] == "completed" for t in graph["transitions"])


@pytest.mark.parametrize(
    ("headers", "body", "status", "says"),
    [
        ({}, {"command": "hold"}, 401, "missing token"),
        ({"Authorization": "Bearer nope"}, {"command": "hold"}, 401, "wrong token"),
        ({"Authorization": TOKEN}, {"command": "hold"}, 401, "wrong token"),  # no scheme
        ({**AUTH, "Origin": "http://evil.example"}, {"command": "hold"}, 403, "cross-origin"),
        ({**AUTH, "Origin": "null"}, {"command": "hold"}, 403, "cross-origin"),
        (AUTH, "{not json", 400, "not JSON"),
        (AUTH, ["hold"], 400, "body must be"),
        (AUTH, {"command": "hold", "extra": 1}, 400, "body must be"),
        (AUTH, {"command": "fly"}, 422, "unknown operator command 'fly'"),
        (AUTH, {"command": "jog", "args": {"distance_m": 3}}, 422, "over the 0.5 m"),
        (AUTH, {"command": "hold", "args": [1]}, 422, "args must be a mapping"),
        (AUTH, "x" * 5000, 413, "over 4096"),
    ],
)
def test_every_malformed_or_unauthorised_command_is_refused_and_nothing_is_queued(
    headers: dict[str, str], body: object, status: int, says: str
) -> None:
    run = PacedRun()
    client = _client(run)
    data = body if isinstance(body, str) else json.dumps(body)
    r = client.post("/api/commands", content=data, headers={"Content-Type": "application/json", **headers})
    assert r.status_code == status, r.text
    assert says in r.json()["error"]
    if status == 401:
        assert r.headers["www-authenticate"] == "Bearer"
    assert not run.session.commands  # nothing reached the run


def test_commands_are_posts_of_json_only() -> None:
    run = PacedRun()
    client = _client(run)
    assert client.get("/api/commands", headers=AUTH).status_code == 405
    assert client.get("/api/commands?command=hold&token=" + TOKEN).status_code == 405
    r = client.post("/api/commands", data={"command": "hold"}, headers=AUTH)  # a form post
    assert r.status_code == 415
    assert client.post("/api/commands", content="{}", headers={**AUTH, "Cookie": f"token={TOKEN}"}).status_code == 415
    assert not run.session.commands


def test_a_host_header_the_server_was_not_bound_for_is_refused() -> None:
    run = PacedRun()
    client = TestClient(create_app(run.source, token=TOKEN), base_url="http://rebound.example")
    assert client.get("/api/state").status_code == 400


@pytest.mark.slow
def test_hold_and_resume_through_the_api_the_stream_and_the_end(tmp_path: Path) -> None:
    run = PacedRun(out_dir=tmp_path / "r")
    client = _client(run)
    run.start()
    run.wait_until(lambda: (run.source.state()["step"] == 0 and run.source.state()["availability"]["hold"] is None))
    r = client.post("/api/commands", json={"command": "hold"}, headers=AUTH)
    assert (r.status_code, r.json()["accepted"]) == (202, True)
    again = client.post("/api/commands", json={"command": "hold"}, headers=AUTH)
    assert again.status_code == 409 and again.json()["reason"] == "already held"
    run.wait_until(lambda: run.source.state()["held"] and run.source.state()["availability"]["resume"] is None)
    state = client.get("/api/state").json()
    assert state["held"] and state["availability"]["hold"] == "already held"
    assert state["availability"]["jog"] is None and state["availability"]["switch"]
    run.wait_until(lambda: abs(client.get("/api/state").json()["speed_mps"]) < 1e-3)
    assert client.post("/api/commands", json={"command": "resume"}, headers=AUTH).status_code == 202
    messages = []
    with client.stream("GET", "/api/events") as stream:
        assert stream.headers["content-type"].startswith("text/event-stream")
        for line in stream.iter_lines():
            if line.startswith("data: "):
                messages.append(json.loads(line[6:]))
                if messages[-1]["type"] == "end":
                    break
    result = run.join()
    assert result.result == "completed"
    kinds = {m["type"] for m in messages}
    assert {"state", "row", "event", "end"} <= kinds
    rows = [m["row"] for m in messages if m["type"] == "row"]
    transitions = sum(1 for m in messages if m["type"] == "event" and m["event"]["event"] == "transition")
    periods = round((rows[-1]["t_s"] - rows[0]["t_s"]) / 0.1)  # since the stream was opened
    assert periods + transitions + 1 >= len(rows) >= periods - 1  # thinned to 10 Hz, plus each state's last row
    detection = next(m["event"] for m in messages if m["type"] == "event" and m["event"]["event"] == "detection")
    assert any(r["t_s"] == pytest.approx(detection["t_s"]) and r["detector_statistic"] == pytest.approx(detection["statistic"])
               for r in rows)  # the detection's peak is not thinned away
    assert any(m["event"]["event"] == "run_ended" for m in messages if m["type"] == "event")
    late = client.post("/api/commands", json={"command": "hold"}, headers=AUTH)
    assert late.status_code == 409 and late.json()["reason"] == "the run has ended"
    events = [json.loads(x) for x in (tmp_path / "r" / "events.jsonl").read_text().splitlines()]
    ops = [(e["command"], e["source"], e["accepted"]) for e in events if e["event"] == "operator_command"]
    assert ops == [("hold", "console", True), ("hold", "console", False), ("resume", "console", True)]


def test_a_finished_run_is_served_read_only_at_any_moment(tmp_path: Path) -> None:
    from airo_mission.engine.session import execute
    from airo_mission.mission.loader import load_mission
    from airo_mission.operator.console.replay import ReplaySource

    run_dir = tmp_path / "r"
    execute(load_mission(ROOT / "missions" / "course-A.yaml"), backend_name="sim", out_dir=run_dir)
    events = [json.loads(x) for x in (run_dir / "events.jsonl").read_text().splitlines()]
    traverse_t = next(e["t_s"] for e in events if e["event"] == "phase_entered" and e["phase"] == "traverse")
    client = TestClient(create_app(ReplaySource(run_dir), allowed_hosts=["testserver"]))
    at = client.get(f"/api/state?t={traverse_t + 0.2}").json()
    assert (at["step"], at["kind"], at["phase"], at["mode"]) == (1, "tbranch", "traverse", "ANGLE")
    assert at["read_only"] and not at["live"] and all(at["availability"].values())
    assert at["result"] is None and client.get("/api/state").json()["result"] == "completed"
    assert client.get("/api/state?t=nan").status_code == 400
    assert client.get("/api/state?t=soon").status_code == 400
    history = client.get("/api/history").json()
    assert history["events"] == events and 200 < len(history["rows"]) < 240  # 22 s at 10 Hz, each state's last
    detection = next(e for e in events if e["event"] == "detection")
    assert any(r["t_s"] == pytest.approx(detection["t_s"]) and r["detector_statistic"] == pytest.approx(
        detection["statistic"], abs=1e-4) for r in history["rows"])  # the CSV's 4 decimals
    assert "step1_traverse" in [c for s in client.get("/api/graph").json()["states"] for c in s["children"]]
    r = client.post("/api/commands", json={"command": "hold"}, headers=AUTH)
    assert r.status_code == 403 and "read-only" in r.json()["error"]
    with client.stream("GET", "/api/events") as stream:
        assert [json.loads(x[6:])["type"] for x in stream.iter_lines() if x.startswith("data: ")] == ["state", "end"]


def test_the_console_binds_to_loopback_unless_told() -> None:
    assert parse_bind("8080") == ("127.0.0.1", 8080)
    assert parse_bind("0.0.0.0:9000") == ("0.0.0.0", 9000)
    for bad in ("http", "host:", "1:99999"):
        with pytest.raises(ConfigError, match="--console"):
            parse_bind(bad)
    server = ConsoleServer(*parse_bind("0"))
    try:
        assert server.sock.getsockname()[0] == "127.0.0.1" and server.port > 0
        assert server.url.startswith(f"http://127.0.0.1:{server.port}/?token=") and len(server.token) >= 32
        assert "evil.example" not in server.allowed_hosts
    finally:
        server.stop()


def test_a_taken_port_or_a_missing_extra_is_one_line_exit_2_before_any_run_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    taken = socket.socket()
    taken.bind(("127.0.0.1", 0))
    taken.listen(1)
    try:
        port = taken.getsockname()[1]
        out = tmp_path / "run"
        mission = str(ROOT / "missions" / "course-A.yaml")
        assert main(["dry-run", mission, "--out", str(out), "--console", f"127.0.0.1:{port}"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "cannot listen there" in err[0] and not out.exists()
    finally:
        taken.close()
    monkeypatch.setitem(__import__("sys").modules, "uvicorn", None)  # as if the extra were not installed
    assert main(["dry-run", mission, "--out", str(out), "--console", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["airo-mission: error: --console needs the 'console' extra: pip install "
                   "'airo-mission[console]' (missing: uvicorn)"] and not out.exists()
    monkeypatch.setitem(__import__("sys").modules, "foxglove", None)
    assert main(["dry-run", mission, "--out", str(out), "--foxglove"]) == 2
    assert "--foxglove needs the 'foxglove' extra" in capsys.readouterr().err and not out.exists()


def test_non_finite_sensor_values_reach_the_page_as_null_and_never_break_the_tick() -> None:
    import asyncio
    import math

    from airo_mission.telemetry.rows import ROW_FIELDS, TelemetryRow

    run = PacedRun()

    async def one_message() -> str | None:
        q = run.source.subscribe()
        values = {c: math.nan for c in ROW_FIELDS} | {"t_s": 1.0, "state": "step0", "mode": "BRAKE"}
        run.source.row(TelemetryRow(**values))  # as a faulting sensor gives them, from the tick thread
        return await asyncio.wait_for(q.get(), 5)

    text = asyncio.run(one_message())
    assert text is not None
    doc = json.loads(text)  # strict JSON: NaN would not parse in a browser
    assert doc["row"]["odometry_m"] is None and doc["state"]["distance_m"] is None and doc["state"]["mode"] == "BRAKE"


def test_view_serves_a_finished_run_until_sigterm_and_refuses_a_non_run_directory(tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys
    import time
    import urllib.request

    assert main(["view", str(tmp_path)]) == 2
    run_dir = tmp_path / "r"
    assert main(["dry-run", str(ROOT / "missions" / "course-A.yaml"), "--out", str(run_dir), "--quiet"]) == 0
    proc = subprocess.Popen([sys.executable, "-m", "airo_mission.cli", "view", str(run_dir), "--console", "0"],
                            stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stderr.readline() if proc.stderr else ""  # blocks until the server listens
        assert "read-only" in line and "token" not in line, line
        url = line.split()[2]
        with urllib.request.urlopen(url + "api/state", timeout=30) as r:
            assert json.loads(r.read())["result"] == "completed"
        req = urllib.request.Request(url + "api/commands", data=b'{"command": "hold"}', method="POST",
                                     headers={"Content-Type": "application/json", "Authorization": "Bearer x"})
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(req, timeout=30)
        assert refused.value.code == 403
    finally:
        proc.send_signal(signal.SIGTERM)
        deadline = time.monotonic() + 60
        while proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
    assert proc.returncode == 0


def test_a_note_from_the_console_is_recorded_at_its_distance_and_in_the_observations(tmp_path: Path) -> None:
    run = PacedRun(out_dir=tmp_path / "r")
    client = _client(run)
    run.start()
    run.wait_until(lambda: run.source.state()["step"] == 0 and run.source.state()["availability"]["note"] is None)
    r = client.post("/api/commands", json={"command": "note", "args": {"text": "crack at the weld"}}, headers=AUTH)
    assert (r.status_code, r.json()["accepted"]) == (202, True)
    empty = client.post("/api/commands", json={"command": "note", "args": {"text": ""}}, headers=AUTH)
    assert empty.status_code == 422  # malformed: refused before it is queued
    assert run.join().result == "completed"
    events = [json.loads(x) for x in (tmp_path / "r" / "events.jsonl").read_text().splitlines()]
    (note,) = [e for e in events if e["event"] == "operator_command" and e["command"] == "note"]
    assert note["args"] == {"text": "crack at the weld"} and note["source"] == "console" and note["distance_m"] > 0
    assert "crack at the weld" in (tmp_path / "r" / "observations.csv").read_text()
    page = client.get("/").text
    assert 'data-command="note"' in page and 'id="note-text"' in page
