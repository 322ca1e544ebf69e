"""Foxglove live: a client speaking Foxglove's WebSocket protocol receives the run's channels."""

from __future__ import annotations

import json
import re
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

from airo_mission.telemetry.channels import SCHEMAS, TOPICS

ROOT = Path(__file__).resolve().parent.parent
PROTOCOLS = ("foxglove.websocket.v1", "foxglove.sdk.v1")
URL = re.compile(r"airo-mission foxglove: (ws://127\.0\.0\.1:\d+)")
MISSION = """\
version: 1
name: fox-straight
pipe: courses/A
control: {torque_nm: -1.0, speed_mps: 0.03}
steps:
  - straight: {distance_m: 0.45}  # 15 s at 0.03 m/s
"""


def _start(tmp_path: Path, *command: str) -> tuple[subprocess.Popen[str], str]:
    """The short mission under ``command`` with ``--foxglove 0``; the process and the URL it printed."""
    mission = tmp_path / "m.yaml"
    mission.write_text(MISSION)
    proc = subprocess.Popen(
        [sys.executable, "-m", "airo_mission.cli", command[0], str(mission), *command[1:], "--quiet",
         "--foxglove", "0", "--out", str(tmp_path / "run")],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, cwd=tmp_path,
    )
    assert proc.stderr is not None
    match = None
    deadline = time.monotonic() + 120
    while match is None and time.monotonic() < deadline and proc.poll() is None:
        match = URL.search(proc.stderr.readline())
    if match is None:
        proc.kill()
        raise AssertionError("no foxglove URL on stderr")
    return proc, match.group(1)


@pytest.mark.slow
def test_a_foxglove_client_gets_the_advertisements_and_a_message_on_every_channel(tmp_path: Path) -> None:
    from websockets.sync.client import connect

    proc, url = _start(tmp_path, "dry-run", "--realtime")
    try:
        got: dict[int, list[bytes]] = {}
        # foxglove-sdk 0.30 accepts the protocol under its new name only; the Foxglove app offers both
        with connect(url, subprotocols=[*PROTOCOLS], open_timeout=60) as ws:  # type: ignore[list-item]
            assert ws.subprotocol in PROTOCOLS
            channels: dict[str, dict] = {}
            while len(channels) < len(TOPICS):
                msg = ws.recv(timeout=60)
                if isinstance(msg, str):
                    doc = json.loads(msg)
                    if doc["op"] == "advertise":
                        channels.update({c["topic"]: c for c in doc["channels"]})
            for topic in TOPICS:
                c = channels[topic]
                assert (c["encoding"], c["schemaEncoding"], c["schemaName"]) == ("json", "jsonschema", SCHEMAS[topic][0])
                assert json.loads(c["schema"]) == SCHEMAS[topic][1]
            subs = {i: channels[t]["id"] for i, t in enumerate(TOPICS, 1)}
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": i, "channelId": c}
                                                                      for i, c in subs.items()]}))
            deadline = time.monotonic() + 120  # the run ends with a step, a transition and run_ended
            while len(got) < len(TOPICS) and time.monotonic() < deadline:
                msg = ws.recv(timeout=120)
                if isinstance(msg, bytes) and msg[0] == 0x01:  # MessageData
                    sub_id, _log_time_ns = struct.unpack_from("<IQ", msg, 1)
                    got.setdefault(sub_id, []).append(msg[13:])
        assert set(got) == set(subs), f"messages on {[TOPICS[i - 1] for i in got]} only"
        row = json.loads(got[1][0])
        assert set(row) == set(SCHEMAS["/telemetry"][1]["properties"]) and row["state"] == "step0"
        assert "event" in json.loads(got[2][0]) and "state" in json.loads(got[3][0])
        proc.wait(timeout=120)
        assert proc.returncode == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_the_shipped_layout_is_the_generated_one_and_names_only_fields_the_channels_have() -> None:
    from airo_mission.operator.foxglove_layout import layout_json

    text = (ROOT / "docs" / "foxglove-layout.json").read_text(encoding="utf-8")
    assert text == layout_json()
    paths = re.findall(r'"(?:value|topicPath)": "(/[a-z]+)(?:\.([a-z0-9_]+))?"', text)
    assert {topic for topic, _ in paths} == set(TOPICS)
    for topic, field in paths:
        if field:
            assert field in SCHEMAS[topic][1]["properties"], (topic, field)
    for field in ("psi1_deg", "psi2_deg", "theta3_deg", "theta3d_deg", "tau3_nm"):
        assert ("/telemetry", field) in paths


@pytest.mark.slow
def test_over_can_the_raw_frames_go_to_can_frames(tmp_path: Path) -> None:
    """``run --backend can --emulate --foxglove``: the robot's frames and the host's commands, as they pass."""
    from websockets.sync.client import connect

    from airo_mission.backends.can.protocol import COMMAND_ID

    proc, url = _start(tmp_path, "run", "--backend", "can", "--emulate")
    try:
        frames: list[dict] = []
        with connect(url, subprotocols=[*PROTOCOLS], open_timeout=60) as ws:  # type: ignore[list-item]
            channel = None
            while channel is None:
                msg = ws.recv(timeout=60)
                if isinstance(msg, str) and json.loads(msg)["op"] == "advertise":
                    channel = next((c for c in json.loads(msg)["channels"] if c["topic"] == "/can/frames"), None)
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 7, "channelId": channel["id"]}]}))
            deadline = time.monotonic() + 60
            while len({f["dir"] for f in frames}) < 2 and time.monotonic() < deadline:
                msg = ws.recv(timeout=60)
                if isinstance(msg, bytes) and msg[0] == 0x01:
                    frames.append(json.loads(msg[13:]))
        assert {f["dir"] for f in frames} == {"rx", "tx"}
        sent = [f for f in frames if f["dir"] == "tx"]
        assert all(f["id"] == COMMAND_ID and len(bytes.fromhex(f["data"])) == 8 for f in sent)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def _advertised_topics(url: str, **connect_kw: object) -> set[str]:
    """Open a Foxglove WebSocket through the guard and read the channel advertisement."""
    from websockets.sync.client import connect

    with connect(url, subprotocols=[*PROTOCOLS], open_timeout=30, **connect_kw) as ws:  # type: ignore[arg-type]
        while True:
            doc = ws.recv(timeout=30)
            if isinstance(doc, str) and json.loads(doc)["op"] == "advertise":
                return {c["topic"] for c in json.loads(doc)["channels"]}


def test_a_handshake_from_another_web_page_or_for_another_host_is_refused(capfd: pytest.CaptureFixture[str]) -> None:
    """issue 29 item 4: the Foxglove server accepted any Origin, so any page the operator had open read the run."""
    from websockets.exceptions import InvalidStatus
    from websockets.sync.client import connect

    from airo_mission.operator.foxglove_bridge import FoxgloveBridge

    bridge = FoxgloveBridge(0, name="guard-test", allowed_origins=["https://foxglove.example.org"])
    try:
        assert bridge.url.startswith("ws://127.0.0.1:") and bridge.guard.sock.getsockname()[0] == "127.0.0.1"
        for origin in ("https://evil.example", "null", "http://127.0.0.1:8080"):
            with pytest.raises(InvalidStatus) as refused:
                connect(bridge.url, subprotocols=[*PROTOCOLS], origin=origin, open_timeout=30)  # type: ignore[list-item,arg-type]
            assert refused.value.response.status_code == 403, origin
        # DNS rebinding: a hostile name resolved to 127.0.0.1 carries its own name in Host
        with pytest.raises(InvalidStatus) as refused:
            connect(bridge.url, subprotocols=[*PROTOCOLS], additional_headers={"Host": f"evil.example:{bridge.port}"},
                    open_timeout=30)  # type: ignore[list-item]
        assert refused.value.response.status_code == 400
        assert [status for status, _ in bridge.guard.refused] == [403, 403, 403, 400]
        said = capfd.readouterr().err  # the operator sees why (once per reason)
        assert "airo-mission foxglove: refused a connection: Origin 'https://evil.example' is not allowed" in said
        # a native client (no Origin), the Foxglove web app and an origin given on the command line pass,
        # and the relay carries the SDK's protocol both ways
        for kw in ({}, {"origin": "https://app.foxglove.dev"}, {"origin": "https://foxglove.example.org"}):
            assert set(TOPICS) <= _advertised_topics(bridge.url, **kw)
    finally:
        bridge.close()
    with pytest.raises(OSError):  # closed: nothing listens there any more
        socket.create_connection(("127.0.0.1", bridge.port), timeout=5).close()


def test_foxglove_binds_to_loopback_unless_told_and_bad_binds_are_one_line_errors() -> None:
    from airo_mission.errors import ConfigError
    from airo_mission.operator.outputs import parse_foxglove_bind

    assert parse_foxglove_bind("8765") == ("127.0.0.1", 8765)
    assert parse_foxglove_bind("0.0.0.0:0") == ("0.0.0.0", 0)
    for bad in ("x", "70000", "host:"):
        with pytest.raises(ConfigError, match="--foxglove"):
            parse_foxglove_bind(bad)
