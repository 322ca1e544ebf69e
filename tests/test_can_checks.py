"""Frame checks count and reject every kind of bad frame; the fault-injecting bus spoils frames as planned."""

from __future__ import annotations

import itertools
import time

import can
import pytest

from airo_mission.backends.can.checks import FrameChecker, Verdict
from airo_mission.backends.can.faults import FaultPlan, FaultyBus, parse_fault_plan
from airo_mission.backends.can.protocol import COMMAND_ID, JOINT_ID, ROBOT_TO_HOST_IDS, Protocol
from airo_mission.backends.can.sil import unique_channel
from airo_mission.errors import ConfigError

PROTOCOL = Protocol()


def joint(counter: int, psi2: float = -46.0, frame_id: int = JOINT_ID) -> can.Message:
    data = PROTOCOL.encode(JOINT_ID, {"Psi1": -34.5, "Psi2": psi2, "Tau3": -1.0, "ModeEcho": 1}, counter)
    return can.Message(arbitration_id=frame_id, data=data, is_extended_id=False)


def test_each_bad_frame_kind_is_rejected_and_counted() -> None:
    checker = FrameChecker(PROTOCOL, ROBOT_TO_HOST_IDS)
    assert checker.check(joint(0)).verdict is Verdict.OK
    assert checker.check(joint(0)).verdict is Verdict.COUNTER_REPEAT
    ok = checker.check(joint(3))
    assert ok.verdict is Verdict.OK and ok.lost == 2
    assert checker.check(joint(4, psi2=260.0)).verdict is Verdict.OUT_OF_RANGE
    assert checker.check(joint(5)).ok  # the out-of-range frame still moved the counter on
    bad = joint(6)
    bad.data[2] ^= 0x10
    assert checker.check(bad).verdict is Verdict.BAD_CRC
    short = joint(6)
    short.data, short.dlc = short.data[:6], 6
    assert checker.check(short).verdict is Verdict.BAD_LENGTH
    assert checker.check(can.Message(arbitration_id=0x123, data=bytes(8), is_extended_id=False)).verdict is Verdict.UNKNOWN_ID
    assert checker.check(can.Message(arbitration_id=JOINT_ID, data=bytes(8), is_extended_id=True)).verdict is Verdict.UNKNOWN_ID
    cmd = can.Message(arbitration_id=COMMAND_ID, data=PROTOCOL.encode(COMMAND_ID, {}, 0), is_extended_id=False)
    assert checker.check(cmd).verdict is Verdict.WRONG_DIRECTION
    assert checker.check(can.Message(is_error_frame=True)).verdict is Verdict.ERROR_FRAME
    stats = checker.stats.as_dict()
    assert stats["accepted"] == 3 and stats["rejected"] == 8
    assert stats["lost_frames"] == 2 and stats["counter_gaps"] == 1


def _through(plan: FaultPlan, n: int) -> tuple[list[can.Message], FaultyBus]:
    channel = unique_channel("test-faults")
    tx = can.Bus(interface="virtual", channel=channel)
    rx = FaultyBus(can.Bus(interface="virtual", channel=channel), plan)
    try:
        for k in range(n):
            tx.send(joint(k))
        got = []
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline:
            msg = rx.recv(timeout=0.05 if got else 0.5)
            if msg is None:
                break
            got.append(msg)
        return got, rx
    finally:
        tx.shutdown()
        rx.shutdown()


def test_drop_rate_loses_about_that_share() -> None:
    got, bus = _through(FaultPlan(drop_rate=0.5, seed=3), 400)
    assert bus.injected["dropped"] + len(got) == 400
    assert 150 < bus.injected["dropped"] < 250
    checker = FrameChecker(PROTOCOL, ROBOT_TO_HOST_IDS)
    verdicts = [checker.check(m).verdict for m in got]
    assert set(verdicts) == {Verdict.OK}  # losses show as counter gaps, not as bad frames
    assert checker.stats.lost_frames > 100


def test_corruption_and_stale_counters_are_caught_by_the_checks() -> None:
    got, bus = _through(FaultPlan(corrupt_crc_rate=0.2, stale_counter_rate=0.2, unknown_id_rate=0.1, seed=5), 300)
    checker = FrameChecker(PROTOCOL, ROBOT_TO_HOST_IDS)
    for m in got:
        checker.check(m)
    v = checker.stats.verdicts
    assert v[Verdict.BAD_CRC.value] == bus.injected["corrupted_crc"] > 0
    assert v[Verdict.UNKNOWN_ID.value] == bus.injected["unknown_id"] > 0
    # A frozen counter is a repeat unless a corrupted frame in between hid the previous one.
    assert 0 < v[Verdict.COUNTER_REPEAT.value] <= bus.injected["stale_counter"]


def test_delay_keeps_order_and_holds_frames_back() -> None:
    t0 = time.monotonic()
    got, bus = _through(FaultPlan(delay_s=0.1), 20)
    assert time.monotonic() - t0 >= 0.1
    counters = [PROTOCOL.decode(JOINT_ID, m.data)["AliveCounter"] for m in got]
    assert counters == [k % 16 for k in range(20)]
    assert bus.injected["delayed"] == 20


def test_tx_drop_and_time_window() -> None:
    channel = unique_channel("test-faults")
    rx = can.Bus(interface="virtual", channel=channel)
    tx = FaultyBus(can.Bus(interface="virtual", channel=channel), FaultPlan(tx_drop_rate=1.0, start_s=0.2))
    try:
        tx.send(joint(0))  # before the window: goes out
        time.sleep(0.25)
        tx.send(joint(1))  # inside: lost
        received = list(itertools.takewhile(lambda m: m is not None, (rx.recv(timeout=0.1) for _ in range(3))))
        assert len(received) == 1 and tx.injected["tx_dropped"] == 1
    finally:
        tx.shutdown()
        rx.shutdown()


def test_fault_plan_parsing() -> None:
    plan = parse_fault_plan("drop_rate=0.1, delay_s=0.02, ids=0x181+0x182, seed=4")
    assert plan.drop_rate == 0.1 and plan.delay_s == 0.02 and plan.ids == {0x181, 0x182} and plan.seed == 4
    with pytest.raises(ConfigError, match="drop_rate"):
        parse_fault_plan("drop_rate=2")
    with pytest.raises(ConfigError, match="NAME=VALUE"):
        parse_fault_plan("lose=0.1")
    with pytest.raises(ConfigError, match="not a valid value"):
        parse_fault_plan("delay_s=soon")


def test_own_commands_echoed_back_are_ignored_not_bad() -> None:
    checker = FrameChecker(PROTOCOL, ROBOT_TO_HOST_IDS, ignore_ids={COMMAND_ID})
    cmd = can.Message(arbitration_id=COMMAND_ID, data=PROTOCOL.encode(COMMAND_ID, {}, 0), is_extended_id=False)
    assert checker.check(cmd).verdict is Verdict.IGNORED
    assert checker.stats.rejected == 0 and checker.stats.accepted == 0
