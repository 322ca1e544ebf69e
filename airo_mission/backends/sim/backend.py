"""The simulator backend: firmware model + plant + sensor noise, in simulated time.

Each :meth:`SimBackend.read` advances the simulation by one host period
(50 ms) applying the last command sent: the firmware loops run at 1 kHz
(skipped exactly when nothing would change, so a straight run costs a few
microseconds per tick), the wheels move the robot along the pipe network,
and the plant's contact-loss physics moves the joint.

What it does not model (see docs/simulator.md): the posture inside bends,
the robot's own length when turning, roll at tees (assumed aligned with the
tee plane), wheel and motor dynamics beyond speed/torque limits and the
per-drive wheel slip of :mod:`.slip`, electrical
faults other than the injected ones, CAN latency. The engine never reads
:meth:`ground_truth`; it is for campaigns and tests.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from airo_mission.backends.base import (
    Backend,
    BackendContext,
    Command,
    FaultFlag,
    Mode,
    SensorFrame,
)
from airo_mission.backends.sim.contact_loss import Reading
from airo_mission.backends.sim.faults import FaultSchedule
from airo_mission.backends.sim.firmware import FIRMWARE_RATE_HZ, JointFirmware
from airo_mission.backends.sim.noise import SensorNoise
from airo_mission.backends.sim.plant import Plant
from airo_mission.backends.sim.slip import WheelSlip
from airo_mission.backends.sim.traction import SurfaceFriction
from airo_mission.errors import BackendError
from airo_mission.mission.model import SimOptions
from airo_mission.mission.pipe import PipeNetwork
from airo_mission.robot.params import RobotParams
from airo_mission.robot.sensing import psi1_for, psi2_for, theta3_deg

__all__ = ["SimBackend", "PLACEMENT_TOLERANCE_M"]

PLACEMENT_TOLERANCE_M = 0.005
"""The head's initial position is drawn uniformly in [0, this) (odometry still starts at 0)."""


class SimBackend(Backend):
    """The AIRo-5.2 in a simulated pipe network (``pipe=None``: an endless straight 0.104 m pipe).

    ``control_torque_nm`` is the τ3d the straight-pipe posture is computed at
    (the mission's ``control.torque_nm``); ``reading`` picks the reading of
    eqs 9-11 for the contact-loss step (docs/simulator.md).
    """

    Options = SimOptions
    simulated_time = True
    period_s = 0.05

    def __init__(
        self,
        pipe: PipeNetwork | None,
        robot: RobotParams,
        options: SimOptions,
        *,
        control_torque_nm: float = -1.0,
        period_s: float = 0.05,
        reading: Reading = "held",
    ) -> None:
        if period_s <= 0 or not math.isfinite(period_s):
            raise BackendError(f"period_s must be positive, got {period_s}")
        self.pipe = pipe
        self.robot = robot
        self.options = options
        self.control_torque_nm = control_torque_nm
        self.period_s = period_s
        if reading not in ("held", "swinging"):
            raise BackendError(f"reading must be 'held' or 'swinging', got '{reading}'")
        self.reading: Reading = reading
        noise = options.noise
        # a repeated reading is impossible with continuous noise on both pots (not with an ADC step)
        self.noisy_sensors = noise.psi1_sigma_deg > 0 and noise.psi2_sigma_deg > 0 and noise.adc_step_deg == 0
        self._opened = False
        self._closed = False

    @classmethod
    def from_context(cls, ctx: BackendContext) -> SimBackend:
        opts = ctx.options if isinstance(ctx.options, SimOptions) else SimOptions.model_validate(ctx.options or {})
        if ctx.seed is not None:
            opts = opts.model_copy(update={"seed": int(ctx.seed)})
        return cls(ctx.pipe, ctx.robot, opts, control_torque_nm=ctx.mission.control.torque_nm)

    # ------------------------------------------------------------ lifecycle

    def open(self) -> None:
        if self._closed:
            raise BackendError("the simulator backend is closed")
        if self._opened:
            return
        self.plant = Plant(self.pipe, self.robot, self.control_torque_nm, self.reading,
                           as_built=self.options.as_built)
        self.firmware = JointFirmware(self.robot, self.plant.posture.theta3in_deg)
        self.rng = np.random.default_rng(self.options.seed)
        # The robot is placed at the pipe's start to within a few millimetres:
        # this sets where, within a host period, the head reaches each edge.
        self.plant.head_m = float(self.rng.uniform(0.0, PLACEMENT_TOLERANCE_M))
        # The true travel differs from the wheel encoders' by a slip drawn per drive.
        self.slip = WheelSlip(self.options.noise.wheel_slip_sigma, self.rng)
        # The wall's friction varies with its surface: one μ per traverse (a block drawn now).
        self.plant.friction = SurfaceFriction(
            self.robot.wheel_wall_friction_coefficient, self.options.noise.wall_friction_sigma_ln, self.rng
        )
        if self.robot.roll_misalignment_sigma_deg > 0.0:
            # its own child stream, spawned after the friction's: no other draw moves
            self.plant.roll_rng = self.rng.spawn(1)[0]
        self.noise = SensorNoise(self.options.noise, self.rng, self.period_s)
        self.faults = FaultSchedule(self.options.faults)
        self._t = 0.0
        self._seq = 0
        self._theta3 = self.plant.constrained_theta3(self.firmware.theta3in_deg, 0.0)
        self._prev_mode = self.firmware.mode
        self._last_frame: SensorFrame | None = None
        self._n_sub = max(1, int(round(self.period_s * FIRMWARE_RATE_HZ)))
        self._dt_sub = self.period_s / self._n_sub
        self._opened = True

    def close(self) -> None:
        self._closed = True

    def safe_stop(self) -> None:
        if self._opened and not self._closed:
            self.firmware.brake()

    # ------------------------------------------------------------ I/O

    def send(self, command: Command) -> None:
        if self._closed:
            raise BackendError("send on a closed simulator backend")
        if not isinstance(command, Command):
            raise BackendError(f"expected a Command, got {type(command).__name__}")
        if not self._opened:
            self.open()
        if "comm_loss" in self.faults.active(self._t):
            return  # lost on the way; the watchdog will notice
        self.firmware.receive(command, self._t)

    def read(self) -> SensorFrame:
        if self._closed:
            raise BackendError("read on a closed simulator backend")
        if not self._opened:
            self.open()
        self._advance()
        active = self.faults.active(self._t) if self.faults.faults else ()
        if "comm_loss" in active:
            raise BackendError(f"no frame from the robot at t = {self._t:.2f} s (communication lost)")
        if "freeze" in active and self._last_frame is not None:
            return self._last_frame
        frame = self._frame(active)
        self._last_frame = frame
        return frame

    def _advance(self) -> None:
        fw, plant = self.firmware, self.plant
        t0 = self._t
        fw.check_watchdog(t0)
        mode = fw.mode
        if mode != self._prev_mode and not (mode == Mode.BRAKE and self._prev_mode == Mode.ANGLE):
            # braked mid-traverse, the joint is held where it is: the traverse waits (a resumed run goes on
            # with its trajectory) and only another mode after the brake ends it (engine/resume.py)
            if mode == Mode.ANGLE:
                plant.on_angle_mode(t0, plant.displacement_m)
            elif self._prev_mode == Mode.ANGLE:
                plant.on_angle_mode_end()
            self._prev_mode = mode
        speed = fw.wheel_speed_cmd_mps
        slip = self.slip.fraction_for(t0, speed)
        moved = plant.move(t0, self.period_s, speed, fw.roll_rate_cmd_deg_s, plant.displacement_m, slip)
        plant.displacement_m += moved
        self._moved = moved
        n, dt = self._n_sub, self._dt_sub
        if plant.joint_free:
            offset = plant.free_load_nm(self.control_torque_nm) / self.robot.sea_stiffness_nm_per_deg

            def joint(th_in: float, k: int) -> float:
                return th_in - offset

        elif plant.step_changing(t0):
            constrained, step_at = plant.constrained_theta3, plant.step_deg_at

            def joint(th_in: float, k: int) -> float:
                return constrained(th_in, step_at(t0 + k * dt))

        else:
            step = plant.step_deg_at(t0 + self.period_s)
            constrained = plant.constrained_theta3

            def joint(th_in: float, k: int) -> float:
                return constrained(th_in, step)

            if fw.is_quiescent(joint(fw.theta3in_deg, n)):
                self._theta3 = joint(fw.theta3in_deg, n)
                self._t = t0 + self.period_s
                return
        self._theta3 = fw.run(n, dt, joint)
        self._t = t0 + self.period_s
        if plant.pending is not None:
            plant.update_pending(self._theta3)
        elif plant.traversing is not None and fw.mode == Mode.ANGLE:
            plant.update_traversing(fw.command.angle_deg, self._theta3)

    def _frame(self, active: Any) -> SensorFrame:
        fw, r = self.firmware, self.robot
        self._seq += 1
        psi1 = psi1_for(fw.theta3in_deg, r)  # eq. (1)
        psi2 = psi2_for(self._theta3, r)  # eq. (2)
        p1, p2, odo_err = self.noise.apply(self._t, psi1, psi2, self._moved)
        flags = fw.faults(self._theta3)
        if active:
            if "out_of_range" in active:
                p2 = psi2_for(r.middle_joint_max_deg + 30.0, r)
                flags |= FaultFlag.SENSOR_RANGE
            if "nan" in active:
                p1 = p2 = math.nan
            if "torque_spike" in active:
                twist = 1.2 * r.peak_torque_nm / r.sea_stiffness_nm_per_deg
                p1 = psi1_for(theta3_deg(p2, r) + twist, r)  # a spring twist past the peak torque (eqs 1-4)
                flags |= FaultFlag.OVER_TORQUE
        return SensorFrame(
            t_s=self._t,
            seq=self._seq,
            psi1_deg=p1,
            psi2_deg=p2,
            odometry_m=self.plant.displacement_m + odo_err,
            wheel_speed_mps=fw.wheel_speed_cmd_mps,
            roll_deg=self.plant.roll_deg,
            mode=fw.mode,
            faults=flags,
        )

    # ------------------------------------------------------------ evaluation

    def ground_truth(self) -> dict[str, Any]:
        """What really happened (contact losses, traverses, where the head is); never for the engine."""
        if not self._opened:
            return {"contact_losses": [], "traverses": [], "position_m": 0.0, "segment_index": 0}
        p = self.plant
        return {
            "contact_losses": [dict(c) for c in p.contact_losses],
            "traverses": [dict(t) for t in p.traverses],
            "position_m": p.head_m,
            "segment_index": p.segment_index(),
            "jammed": p.jammed,
            "theta3_deg": self._theta3,
            "theta3in_deg": self.firmware.theta3in_deg,
            "wheel_slip": [dict(d) for d in self.slip.drives],
        }
