"""The conformance kit (airo_mission.testing) against every built-in backend and detector.

Backends: the simulator; the CAN backend against its emulator on python-can's
``virtual`` bus (real time, ~4 s); the replay backend on a log recorded here.
Detectors: every name in the ``airo_mission.detectors`` entry-point group, so
a new one is covered without touching this file. The kit must also fail,
with a clear message, on backends and detectors that break the contract.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from can_helpers import straight_mission, write_mission

from airo_mission.backends.base import Backend, Mode
from airo_mission.backends.can.sil import SilCanBackend, build_sim
from airo_mission.backends.replay.backend import ReplayBackend
from airo_mission.backends.sim.backend import SimBackend
from airo_mission.detection.moving_average import MovingAverageDetector, MovingAverageParams
from airo_mission.engine.session import execute
from airo_mission.mission.loader import load_pipe
from airo_mission.mission.model import SimOptions
from airo_mission.registry import DETECTORS, Registry
from airo_mission.robot.params import robot_profile
from airo_mission.testing import check_backend, check_detector

ROBOT = robot_profile("airo-5.2")
PIPE = load_pipe("courses/A")


def _sim(seed: int = 3) -> SimBackend:
    return SimBackend(PIPE, ROBOT, SimOptions(seed=seed))


def test_sim_backend_conforms() -> None:
    report = check_backend(_sim)
    assert report["echoes_mode"] is True and report["simulated_time"] is True


@pytest.mark.slow
def test_can_backend_with_emulator_conforms() -> None:
    def factory() -> Backend:
        return SilCanBackend(ROBOT, build_sim(PIPE, ROBOT, seed=5))

    report = check_backend(factory, ticks=16)
    assert report["echoes_mode"] is True and report["simulated_time"] is False


@pytest.fixture(scope="module")
def can_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("conformance-log")
    loaded = write_mission(root, straight_mission(0.2))
    run_dir = root / "run"
    backend = SilCanBackend(ROBOT, build_sim(loaded.pipe, ROBOT, seed=2), run_dir=run_dir)
    result = execute(loaded, backend=backend, out_dir=run_dir, seed=2)
    assert result.result == "completed", result.summary["reason"]
    return run_dir


@pytest.mark.slow
def test_replay_backend_conforms(can_log: Path) -> None:
    report = check_backend(lambda: ReplayBackend(can_log))
    assert report["echoes_mode"] is False  # the robot did what the log says, not what we command


@pytest.mark.parametrize("name", Registry(DETECTORS, "detector").names())
def test_every_registered_detector_conforms(name: str) -> None:
    cls = Registry(DETECTORS, "detector").get(name)
    report = check_detector(lambda: cls(cls.Params()))
    assert report["detections"] >= 0


def test_moving_average_triggers_on_the_default_samples() -> None:
    report = check_detector(lambda: MovingAverageDetector(MovingAverageParams()))
    assert report["detections"] >= 1  # the 5° step is far over the 1° threshold


# ------------------------------------------------------------------ the kit fails when it should


class _UnseededSim(SimBackend):
    """Draws its own seed: two instances differ."""

    def __init__(self) -> None:
        super().__init__(PIPE, ROBOT, SimOptions(seed=int(np.random.default_rng().integers(0, 2**32))))


class _CloseOnce(SimBackend):
    def __init__(self) -> None:
        super().__init__(PIPE, ROBOT, SimOptions(seed=1))
        self.closes = 0

    def close(self) -> None:
        self.closes += 1
        if self.closes > 1:
            raise RuntimeError("already closed")
        super().close()


class _NoBrake(SimBackend):
    def __init__(self) -> None:
        super().__init__(PIPE, ROBOT, SimOptions(seed=1))

    def safe_stop(self) -> None:
        """Forgets to brake."""


class _SilentAfterClose(SimBackend):
    def __init__(self) -> None:
        super().__init__(PIPE, ROBOT, SimOptions(seed=1))

    def read(self) -> Any:
        if self._closed:
            return self._last_frame
        return super().read()


@pytest.mark.parametrize(
    ("factory", "message"),
    [
        (_UnseededSim, "not deterministic"),
        (_CloseOnce, "already closed"),
        (_NoBrake, "did not leave the robot braked"),
        (_SilentAfterClose, "read() after close()"),
        (lambda: object(), "expected an airo_mission.backends.base.Backend"),
    ],
)
def test_check_backend_catches_broken_backends(factory: Any, message: str) -> None:
    with pytest.raises((AssertionError, RuntimeError), match=message.replace("(", r"\(").replace(")", r"\)")):
        check_backend(factory)


class _Forgetful(MovingAverageDetector):
    """reset() keeps the running sum."""

    def reset(self) -> None:
        self.statistic = math.nan


class _Jittery(MovingAverageDetector):
    _rng = np.random.default_rng()

    def update(self, sample: Any) -> Any:
        out = super().update(sample)
        self.statistic += float(self._rng.normal())
        return out


class _NanCrash(MovingAverageDetector):
    def update(self, sample: Any) -> Any:
        if math.isnan(sample.psi2_deg):
            raise ZeroDivisionError("nan")
        return super().update(sample)


@pytest.mark.parametrize(
    ("cls", "message"),
    [
        (_Forgetful, "reset\\(\\) does not restore"),
        (_Jittery, "not deterministic"),
        (_NanCrash, "update\\(NaN sample\\)"),
    ],
)
def test_check_detector_catches_broken_detectors(cls: Any, message: str) -> None:
    with pytest.raises(AssertionError, match=message):
        check_detector(lambda: cls(MovingAverageParams()))


def test_mode_echo_is_reported_from_frames() -> None:
    b = _sim()
    b.open()
    try:
        assert b.read().mode is Mode.IDLE
    finally:
        b.close()
