"""From a tee's conditions to the joint angle change after contact loss, Δθ3(t).

Chain (section III of the paper, PHYSICS.md):

1. n3(t) from the partial dynamic model (eqs 9-11) with the tee's in-plane
   gravity (:mod:`.contact_loss`).
2. On every route the head sphere rolls over the edge of the tee's
   intersection curve, so its support is released over the travel the
   geometry gives (:mod:`.edge_release`: ρ(y), 0 at the edge, 1 when the
   centre is Rr past it). Eq. (9) under the "held" reading is linear, so the
   n3 drop is the superposition of the partial model's response to a sudden
   loss, each share dρ starting when the robot's advance releases it:
   Δn3(t) = Σ dρ(t') · Δn3_sudden(t − t') (a convolution on the grid).
3. Rubber restoration on the stiffening law F = a·d^p, with the gravity
   preload of the wheel at p3 (the weight of the links the eq.-(10) balance
   does not hold, pressing link 3's wheel on its wall) — :mod:`.rubber`.
4. Eq. (12) with the acos changes adding: Δθ3, and Δψ2 = R2·Δθ3.

The curve is tabulated once per tee (1 ms grid, 3 s) so the plant looks it up
in O(1) per firmware step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from airo_mission.backends.sim.contact_loss import (
    GRAVITY_MPS2,
    ContactLossInputs,
    ContactLossModel,
    Reading,
)
from airo_mission.backends.sim.course_geometry import TeeConditions
from airo_mission.backends.sim.edge_release import released_share
from airo_mission.mission.pipe import PipeNetwork
from airo_mission.robot.geometry import shaft_space_m
from airo_mission.robot.params import RobotParams

__all__ = ["StepCurve", "build_step_curve", "causal_convolution", "gravity_preload_n", "predicted_step_deg", "DETECTION_HORIZON_S"]

GRID_DT_S = 1e-3
GRID_END_S = 3.0
"""The grid runs this long after the support is fully released (the partial model settles within ~1 s)."""
GRID_MAX_S = 30.0
DETECTION_HORIZON_S = 0.2
"""The paper's detection horizon, counted from the sphere leaving the edge."""


def gravity_preload_n(cond: TeeConditions, robot: RobotParams) -> float:
    """Extra load gravity puts on the p3 wheel beyond eq. (10) [N] (≥ 0).

    The weight of links 1 and 2 across the pipe is carried by their supports
    on the lower wall; when that wall is the p3 wheel's (x towards gravity,
    cos γ > 0) half of it (two supports per wall) presses link 3's wheel.
    """
    across = cond.gravity_scale * math.cos(math.radians(cond.gamma_deg))
    share = robot.gravity_preload_fraction  # ½ by default: a rule of thumb, a declared unknown (robot/provenance.py)
    return max(0.0, across) * (robot.link1_mass_kg + robot.link2_mass_kg) * GRAVITY_MPS2 * share


@dataclass(frozen=True)
class StepCurve:
    """Δθ3(t) after contact loss [deg] on a regular grid."""

    dt_s: float
    theta3_change_deg: NDArray[np.float64]
    n3_n: NDArray[np.float64]
    release_s: float = 0.0
    """When the sphere leaves the edge (its centre Rr past it), after contact loss [s]; inf when standing still."""

    def at(self, t_s: float) -> float:
        """Δθ3 at ``t_s`` after contact loss (linear interpolation, held past the end)."""
        if t_s <= 0.0:
            return 0.0
        x = t_s / self.dt_s
        i = int(x)
        arr = self.theta3_change_deg
        if i >= arr.shape[0] - 1:
            return float(arr[-1])
        f = x - i
        return float(arr[i] * (1.0 - f) + arr[i + 1] * f)

    @property
    def settle_s(self) -> float:
        """Time after which the curve no longer changes (for the plant's quiescence test)."""
        return self.dt_s * (self.theta3_change_deg.shape[0] - 1)


def build_step_curve(
    cond: TeeConditions,
    robot: RobotParams,
    torque_nm: float = -1.0,
    speed_mps: float = 0.05,
    reading: Reading = "held",
    pipe_diameter_m: float = 0.104,
) -> StepCurve:
    """The tabulated Δθ3(t) of one tee for a robot driving at ``speed_mps``."""
    model = ContactLossModel(
        robot,
        ContactLossInputs(
            gamma_deg=cond.gamma_deg,
            gravity_scale=cond.gravity_scale,
            torque_nm=torque_nm,
            reading=reading,
            pipe_diameter_m=pipe_diameter_m,
        ),
    )
    v = abs(speed_mps)
    release_s = cond.release_travel_m / v if v > 0.0 else math.inf
    end_s = min(GRID_MAX_S, GRID_END_S + (release_s if math.isfinite(release_s) else 0.0))
    ts = np.arange(0.0, end_s + GRID_DT_S / 2, GRID_DT_S)
    n3_sudden = np.maximum(model.n3(ts), 0.0)
    n0 = float(n3_sudden[0])
    if v > 0.0:
        if cond.rolling_edge is not None:  # the swept model: link 4 turning while the sphere rolls round the edge
            share = cond.rolling_edge.released_share(v * ts)
        else:
            # the rigid sphere's release spans Rr; a declared compliance stretches or shrinks it (course_geometry)
            stretch = robot.sphere_wheel_radius_m / cond.release_travel_m
            share = released_share(v * ts * stretch, robot, pipe_diameter_m)
        d_share = np.diff(share, prepend=0.0)
        drop = causal_convolution(d_share, n0 - n3_sudden)
        n3 = n0 - drop
    else:
        n3 = np.full_like(ts, n0)  # a robot standing at the edge keeps its head on it
    preload = gravity_preload_n(cond, robot)
    dth = _eq12_adding_deg(n0, n3, robot, preload)
    return StepCurve(GRID_DT_S, dth, n3, release_s)


DIRECT_CONVOLUTION_MAX_OPS = 50_000_000
"""Above this many multiply-adds the convolution goes through numpy's FFT instead of the direct sum."""


def causal_convolution(impulses: NDArray[np.float64], kernel: NDArray[np.float64]) -> NDArray[np.float64]:
    """The first ``len(kernel)`` samples of the convolution ``impulses * kernel``, in numpy only.

    Why not scipy.signal.fftconvolve: the simulator is on the import path of
    ``dry-run`` and ``validate``, and scipy costs ~1 s there (issue 25).
    ``impulses`` (dρ) is zero once the sphere has left the edge, so the
    direct sum over its support is exact and cheap (0.65 s × 3.65 s of 1 ms
    samples at 0.05 m/s: 2.4 M multiply-adds); a very slow release falls back
    to a real FFT padded to the full linear length (no wrap-around), as
    fftconvolve did.
    """
    n = kernel.shape[0]
    nonzero = np.flatnonzero(impulses[:n])
    if nonzero.size == 0:
        return np.zeros(n)
    support = impulses[: int(nonzero[-1]) + 1]
    if support.shape[0] * n <= DIRECT_CONVOLUTION_MAX_OPS:
        return np.asarray(np.convolve(support, kernel)[:n], dtype=float)
    size = 1 << int(support.shape[0] + n - 2).bit_length()
    spectrum = np.fft.rfft(support, size) * np.fft.rfft(kernel, size)
    return np.asarray(np.fft.irfft(spectrum, size)[:n], dtype=float)


def _eq12_adding_deg(n0: float, n3: NDArray[np.float64], robot: RobotParams, preload_n: float) -> NDArray[np.float64]:
    """Vectorised :func:`.rubber.restoration_m` + :func:`.rubber.joint_angle_change_deg` (same wheel drop at p2 and p3)."""
    p = robot.rubber_exponent
    a = robot.rubber_ref_force_n / robot.rubber_ref_deflection_m**p
    d = np.power(np.maximum(n3 + preload_n, 0.0) / a, 1.0 / p)
    d0 = (max(n0 + preload_n, 0.0) / a) ** (1.0 / p)
    rest = robot.rubber_unloading_share * (d0 - d)  # as rubber.restoration_m
    hs = shaft_space_m(robot)
    l2, l3 = robot.link2_length_m, robot.link3_length_m
    ch3 = np.arccos(np.clip((hs - 2.0 * rest) / l3, -1.0, 1.0)) - math.acos(hs / l3)
    ch2 = np.arccos(np.clip((hs - rest) / l2, -1.0, 1.0)) - math.acos(hs / l2)
    return np.asarray(np.degrees(ch3 + ch2), dtype=float)


def predicted_step_deg(
    pipe: PipeNetwork,
    tee_index: int,
    robot: RobotParams,
    torque_nm: float = -1.0,
    *,
    speed_mps: float = 0.05,
    at_s: float | None = None,
) -> float:
    """Δψ2 [deg] the simulator predicts ``at_s`` after the head reaches the edge of tee ``tee_index``.

    ``tee_index`` is the segment index of the tee in ``pipe.segments``.
    ``at_s`` None: 0.2 s (the paper's detection horizon) after the sphere
    has left the edge (its centre Rr past it, :mod:`.edge_release`), which at
    0.05 m/s is 0.65 s + 0.2 s after the head's centre reached the edge.
    """
    from airo_mission.backends.sim.course_geometry import tee_conditions
    from airo_mission.errors import ConfigError
    from airo_mission.mission.pipe import PipeTee

    feats = dict(pipe.features)
    tee = feats.get(tee_index)
    if not isinstance(tee, PipeTee):
        tees = [i for i, f in pipe.features if isinstance(f, PipeTee)]
        raise ConfigError(f"segment {tee_index} of pipe '{pipe.name}' is not a tee; tees are at {tees}")
    cond = tee_conditions(tee, robot, pipe.inner_diameter_m)
    curve = build_step_curve(cond, robot, torque_nm, speed_mps, pipe_diameter_m=pipe.inner_diameter_m)
    t = curve.release_s + DETECTION_HORIZON_S if at_s is None else at_s
    return curve.at(t) * robot.pot2_gear_ratio
