"""Software in the loop: the ``can`` backend against its own emulator on an in-process bus.

:class:`SilCanBackend` is a :class:`CanBackend` whose ``open()`` starts an
:class:`Emulator` (wrapping the simulator built exactly as a dry-run builds
it) on a python-can ``virtual`` bus with a unique channel name, and whose
``close()`` stops it. Everything between the two is the real protocol: DBC
frames, counters, CRCs, checks, watchdogs, the frame log. Fault plans can be
put on either side of the link (:mod:`.faults`).
"""

from __future__ import annotations

import itertools
import logging
import os
import uuid
from pathlib import Path
from typing import Any

import can

from airo_mission.backends.base import Backend, BackendContext
from airo_mission.backends.can.backend import CanBackend
from airo_mission.backends.can.emulator import Emulator, EmulatorStats
from airo_mission.backends.can.faults import FaultPlan, FaultyBus
from airo_mission.mission.backend_options import options_for
from airo_mission.mission.loader import LoadedMission
from airo_mission.mission.model import SimOptions
from airo_mission.mission.pipe import PipeNetwork
from airo_mission.registry import BACKENDS, Registry
from airo_mission.robot.params import RobotParams

__all__ = ["SilCanBackend", "build_sim", "sim_for_mission", "sil_backend", "unique_channel"]

_serial = itertools.count(1)
log = logging.getLogger("airo_mission.can")


def unique_channel(prefix: str = "airo-sil") -> str:
    """A virtual-bus channel name no other test or run in this process uses."""
    return f"{prefix}-{os.getpid()}-{next(_serial)}-{uuid.uuid4().hex[:6]}"


def build_sim(
    pipe: PipeNetwork | None,
    robot: RobotParams,
    *,
    seed: int = 0,
    torque_nm: float = -1.0,
    options: SimOptions | None = None,
) -> Backend:
    """The simulator backend the emulator wraps (no second robot model)."""
    from airo_mission.backends.sim.backend import SimBackend

    opts = options if options is not None else SimOptions(seed=seed)
    if options is not None and seed != opts.seed:
        opts = opts.model_copy(update={"seed": seed})
    return SimBackend(pipe, robot, opts, control_torque_nm=torque_nm)


def sim_for_mission(loaded: LoadedMission, seed: int | None) -> Backend:
    """The simulator as ``dry-run`` builds it for this mission and seed."""
    from airo_mission.backends.sim.backend import SimBackend

    spec = loaded.mission.backend
    options = options_for(spec, "sim", Registry(BACKENDS, "backend"))
    ctx = BackendContext(loaded.mission, loaded.pipe, loaded.robot, options, seed=seed)
    return SimBackend.from_context(ctx)


class SilCanBackend(CanBackend):
    """A CAN backend that brings its robot along (emulator on a private virtual bus)."""

    def __init__(
        self,
        robot: RobotParams,
        sim: Backend,
        *,
        sensor_timeout_s: float = 0.2,
        run_dir: str | Path | None = None,
        channel: str | None = None,
        host_faults: FaultPlan | None = None,
        robot_faults: FaultPlan | None = None,
        emulator_options: dict[str, Any] | None = None,
    ) -> None:
        super().__init__(robot, None, sensor_timeout_s=sensor_timeout_s, run_dir=run_dir)
        self.sim = sim
        self.channel = channel or unique_channel()
        self.host_faults = host_faults
        self.robot_faults = robot_faults
        self.emulator_options = dict(emulator_options or {})
        self.emulator: Emulator | None = None
        self.emulator_error: Exception | None = None
        self.emulator_stats: EmulatorStats | None = None  # kept after close
        self._buses: list[can.BusABC] = []

    def open(self) -> None:
        if self._opened:
            return
        robot_bus: can.BusABC = can.Bus(interface="virtual", channel=self.channel)
        host_bus: can.BusABC = can.Bus(interface="virtual", channel=self.channel)
        self._buses = [robot_bus, host_bus]
        if self.robot_faults is not None:
            robot_bus = FaultyBus(robot_bus, self.robot_faults, self.protocol)
            self._buses[0] = robot_bus
        if self.host_faults is not None:
            host_bus = FaultyBus(host_bus, self.host_faults, self.protocol)
            self._buses[1] = host_bus
        self.emulator = Emulator(robot_bus, self.sim, self.robot, **self.emulator_options).start()
        self._given_bus = host_bus
        try:
            super().open()
        except BaseException:
            self._stop_emulator()
            raise

    def close(self) -> None:
        try:
            super().close()
        finally:
            self._stop_emulator()

    def _stop_emulator(self) -> None:
        if self.emulator is not None:
            self.emulator_stats = self.emulator.stats
            try:
                self.emulator.stop()
            except Exception as exc:  # the robot side crashed: the host saw it go silent (a fault)
                self.emulator_error = exc
                log.error("emulator failed: %s: %s", type(exc).__name__, exc)
            finally:
                self.emulator = None
                for bus in self._buses:
                    bus.shutdown()
                self._buses = []


def sil_backend(
    loaded: LoadedMission,
    *,
    run_dir: str | Path | None = None,
    seed: int | None = None,
    **kwargs: Any,
) -> SilCanBackend:
    """The software-in-the-loop backend for a mission: same simulator and seed as its dry-run."""
    return SilCanBackend(
        loaded.robot,
        sim_for_mission(loaded, seed),
        sensor_timeout_s=loaded.mission.safety.sensor_timeout_s,
        run_dir=run_dir,
        **kwargs,
    )
