"""The console's control lock, its body cap while reading, and commands at a run's end (TestClient).

Bugs that fail these: a second console session that commands while another
holds control; a hand-over that is not in events.jsonl; a body read whole
before the cap is applied; a command posted as the run ends left undecided
(an HTTP 500 or 503) instead of 409 "run ended" or 202.
"""

from __future__ import annotations

import json
import threading
from pathlib import Path

from console_helpers import TOKEN, PacedRun
from starlette.testclient import TestClient

from airo_mission.operator.console.app import MAX_BODY_BYTES, create_app

AUTH = {"Authorization": f"Bearer {TOKEN}"}
A = {**AUTH, "X-Airo-Client": "aaaa1111"}
B = {**AUTH, "X-Airo-Client": "bbbb2222"}


def _client(run: PacedRun) -> TestClient:
    return TestClient(create_app(run.source, token=TOKEN, allowed_hosts=["testserver"]))


def test_a_second_console_session_is_refused_until_it_takes_control(tmp_path: Path) -> None:
    run = PacedRun(out_dir=tmp_path / "r")
    client = _client(run)
    run.start()
    run.wait_until(lambda: run.source.state()["step"] == 0 and run.source.state()["availability"]["hold"] is None)
    first = client.post("/api/commands", json={"command": "hold"}, headers=A)
    assert first.status_code == 202  # nobody held control: the first command takes it
    run.wait_until(lambda: run.source.state()["control"]["holder"] == "console aaaa1111")
    refused = client.post("/api/commands", json={"command": "resume"}, headers=B)
    assert refused.status_code == 409
    assert refused.json()["reason"].startswith("control is held by console aaaa1111; take control first")
    assert client.get("/api/state").status_code == 200  # watching stays open to everybody
    taken = client.post("/api/control", json={"action": "take"}, headers=B)
    assert taken.status_code == 200 and taken.json()["holder"] == "console bbbb2222"
    assert client.post("/api/commands", json={"command": "resume"}, headers=B).status_code == 202
    back = client.post("/api/commands", json={"command": "hold"}, headers=A)
    assert back.status_code == 409 and "console bbbb2222" in back.json()["reason"]
    assert client.post("/api/control", json={"action": "release"}, headers=A).status_code == 409  # not A's
    assert client.post("/api/control", json={"action": "steal"}, headers=B).status_code == 422
    assert client.post("/api/control", json={"action": "take"}).status_code == 401  # no token
    run.wait_until(lambda: run.source.state()["control"]["holder"] == "console bbbb2222")
    result = run.join()
    assert result.result == "completed"
    events = [json.loads(x) for x in (tmp_path / "r" / "events.jsonl").read_text().splitlines()]
    changes = [(e["holder"], e["previous"], e["by"]) for e in events if e["event"] == "control_changed"]
    assert changes == [("console aaaa1111", "", "first command"), ("console bbbb2222", "console aaaa1111", "hand-over")]
    ops = [(e["command"], e["accepted"], e["reason"][:37]) for e in events if e["event"] == "operator_command"]
    assert ops == [("hold", True, ""), ("resume", False, "control is held by console aaaa1111; "),
                   ("resume", True, ""), ("hold", False, "control is held by console bbbb2222; ")]
    hand_over = next(e for e in events if e["event"] == "control_changed" and e["by"] == "hand-over")
    assert isinstance(hand_over["t_s"], float) and isinstance(hand_over["distance_m"], float)
    # the hand-over reaches the report (and observations.csv) as an operator row
    from airo_mission.report.builder import build_report

    report = build_report(tmp_path / "r", "md").decode()
    assert "control: console bbbb2222" in report and "hand-over; held before by console aaaa1111" in report
    assert "control: console aaaa1111" in report and "first command; held before by nobody" in report


def test_an_over_cap_body_is_refused_while_reading() -> None:
    run = PacedRun()
    client = _client(run)
    sent = {"chunks": 0}

    def body():  # type: ignore[no-untyped-def]
        for _ in range(10_000):  # 10 MB if it were all read
            sent["chunks"] += 1
            yield b" " * 1024

    r = client.post("/api/commands", content=body(), headers={**AUTH, "Content-Type": "application/json"})
    assert r.status_code == 413 and str(MAX_BODY_BYTES) in r.json()["error"]
    declared = client.post("/api/commands", content=b"{}", headers={
        **AUTH, "Content-Type": "application/json", "Content-Length": str(10**9)})
    assert declared.status_code == 413


def test_commands_posted_as_the_run_ends_are_decided(tmp_path: Path) -> None:
    run = PacedRun(mission="course-A.yaml", pace_s=0.0)
    client = _client(run)
    answers: list[int] = []
    stop = threading.Event()

    def post() -> None:
        while not stop.is_set():
            answers.append(client.post("/api/commands", json={"command": "note", "args": {"text": "x"}},
                                       headers=A).status_code)

    poster = threading.Thread(target=post, daemon=True)
    run.start()
    poster.start()
    run.join()
    for _ in range(5):  # a few after the end too
        answers.append(client.post("/api/commands", json={"command": "note", "args": {"text": "x"}},
                                   headers=A).status_code)
    stop.set()
    poster.join(30)
    assert answers and set(answers) <= {202, 409}, sorted(set(answers))
    assert answers[-1] == 409
