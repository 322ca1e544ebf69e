"""ROC benchmark of the T-branch detectors on the simulator (issues 7 and 17).

For every course A-J and every seeded trial the simulator backend is driven
directly in torque mode (τ3d = −1 Nm, 0.05 m/s) towards the junction; the
detector is armed ``approach`` = 0.2-0.3 m before it (uniform, as in the
paper's experiments) and the first tick is shortened by a random fraction so
that the contact loss falls anywhere inside a 50 ms sample. Because the
robot never switches mode here, one sensor stream serves every detector
configuration: each is fed the same frames. A trial is *detected* when the
first trigger comes in time by what really fails an attempt in the simulator
(:mod:`airo_mission.detection.deadline`): 0 ≤ latency ≤ allowed travel / true
speed − one tick of command delay − the joint's lag before it bends (measured
per course on the noise-free firmware model, ``bend_lag_s``), e.g. 0.74 s on
D and 0.69 s on H (the sphere leaves the edge only 0.65 s after the contact
loss time, its centre at the edge); a trigger before the contact loss
(``SimBackend.ground_truth()``) is an early (false) trigger, counted per
approach (``early_rate``). False triggers per 100 m and per approach come from
an endless straight pipe (``SimBackend(pipe=None)``) under the same noise:
per 100 m with the detector armed in windows of ``search_m`` = 0.5 m (the
tbranch step's default search length) and re-armed after every trigger; per
approach as the share of consecutive 0.5 m approaches (reset at the start of
each) with any trigger.

Prints one JSON document: ``{"detectors": [{"name", "params", "courses": {"A":
{"detect_rate", "deadline_s_median", "latency_s_median", "early_rate"}, ...},
"false_triggers_per_100m", "false_triggers_per_approach", "min_detect_rate"}],
"bend_lag_s": {...}, "oracle_bound": {...}, "noise_variants": [...], ...}``.
``--plot FILE`` draws the curves (docs/detection-roc.png).

    python bench/bench_detection.py [--trials N] [--straight-m M] [--quick] [--plot FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from airo_mission.backends.base import Command, Mode
from airo_mission.backends.sim.backend import SimBackend
from airo_mission.control.trajectory import cosine_angle_deg
from airo_mission.detection.base import Detector, DetectorSample
from airo_mission.detection.deadline import TICK_S, deadline_s, in_time, rate, window_level
from airo_mission.mission.loader import load_mission, load_pipe
from airo_mission.mission.model import NoiseOptions, SimOptions
from airo_mission.registry import DETECTORS, Registry
from airo_mission.robot.params import RobotParams, robot_profile
from airo_mission.robot.sensing import tau3_nm

COURSES = "ABCDEFGHIJ"
MISSIONS = Path(__file__).resolve().parent.parent / "missions"
SPEED_MPS = 0.05
TORQUE_NM = -1.0
SEARCH_M = 0.5
AFTER_LOSS_S = 1.25
"""How long each course's stream runs past the contact loss [s]: longer than the longest deadline
(A and F, 1.13 s at 0.05 m/s), so a trigger that is still in time is never cut off."""

#: Threshold ranges (ROC) of each detector; the other parameters stay at their defaults.
SWEEPS: dict[str, tuple[str, list[float]]] = {
    "moving_average": ("threshold_deg", [0.6, 0.7, 0.8, 0.9, 1.0, 1.2, 1.5]),
    "cusum": ("threshold_sigma", [1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0]),
    "sea_torque": ("threshold_sigma", [3.25, 3.5, 3.75, 3.85, 4.0, 4.25, 4.5, 5.0]),
}
QUICK_SWEEPS: dict[str, tuple[str, list[float]]] = {
    "moving_average": ("threshold_deg", [0.8, 1.0]),
    "cusum": ("threshold_sigma", [3.0]),
    "sea_torque": ("threshold_sigma", [3.85]),
}
#: Noise variants (NoiseOptions overrides) reported at each detector's default threshold.
VARIANTS: dict[str, dict[str, float]] = {
    "default": {},
    "spikes": {"spike_rate_hz": 0.5, "spike_amplitude_deg": 2.0},
    "drift": {"drift_deg_per_s": 0.05},
    "sigma_0.4": {"psi1_sigma_deg": 0.4, "psi2_sigma_deg": 0.4},
    "ar1_0.8": {"ar1_coefficient": 0.8},
    "adc_0.1": {"adc_step_deg": 0.1},
}
VARIANT_CONFIGS: list[tuple[str, dict[str, float]]] = [
    ("moving_average", {"threshold_deg": 1.0}),
    ("moving_average", {"threshold_deg": 0.8}),
    ("cusum", {}),
    ("sea_torque", {}),
]


@dataclass
class Stream:
    """One armed sensor stream: samples and, for a course, the true contact-loss time."""

    samples: list[DetectorSample]
    loss_t_s: float | None
    distance_m: float
    deadline_s: float = math.inf
    """The latest trigger latency that still takes the exit (:func:`~airo_mission.detection.deadline.deadline_s`)."""


def _sample(frame: Any, robot: RobotParams) -> DetectorSample:
    return DetectorSample(
        frame.t_s, frame.psi1_deg, frame.psi2_deg, tau3_nm(frame.psi1_deg, frame.psi2_deg, robot), frame.odometry_m
    )


def course_omega(course: str) -> float:
    """ω of eq. (17) in the course's mission (1.6 rad/s, 1.2 on G and H)."""
    loaded = load_mission(MISSIONS / f"course-{course}.yaml")
    return next(s.tbranch.trajectory.omega_rad_s for s in loaded.mission.steps if hasattr(s, "tbranch"))


def bend_lag_s(course: str, robot: RobotParams, omega_rad_s: float | None = None, speed_mps: float = SPEED_MPS) -> float:
    """Time from the switch to angle control until the traverse is decided (the joint starts to bend).

    Measured on the noise-free, slip-free simulator driven as the tbranch step
    drives it: a trigger 2 ticks after contact loss, the torque command on the
    trigger tick, eq. (17) from the next tick on. The lag is the head's travel
    between the switch and the decision over the speed (a whole number of
    ticks: the decision is taken at tick ends).
    """
    omega = course_omega(course) if omega_rad_s is None else omega_rad_s
    quiet = NoiseOptions(psi1_sigma_deg=0.0, psi2_sigma_deg=0.0, odometry_sigma_m_per_m=0.0, wheel_slip_sigma=0.0,
                         wall_friction_sigma_ln=0.0)
    sim = SimBackend(load_pipe(f"courses/{course}"), robot, SimOptions(seed=1, noise=quiet), control_torque_nm=TORQUE_NM)
    drive = Command(Mode.TORQUE, torque_nm=TORQUE_NM, wheel_speed_mps=speed_mps)
    trigger: int | None = None
    with sim:
        for i in range(100_000):
            if trigger is not None and i > trigger + 1:
                theta3d = cosine_angle_deg((i - trigger - 1) * TICK_S, 35.0, 15.0, omega)
                sim.send(Command(Mode.ANGLE, torque_nm=TORQUE_NM, angle_deg=theta3d, wheel_speed_mps=speed_mps))
            else:
                sim.send(drive)
            sim.read()
            truth = sim.ground_truth()
            if trigger is None and truth["contact_losses"]:
                trigger = i + 2
            if truth["traverses"]:
                tr = truth["traverses"][0]
                if tr["turn_distance_past_loss_m"] is None:
                    break
                return round((tr["turn_distance_past_loss_m"] - tr["switch_distance_past_loss_m"]) / speed_mps, 4)
            if trigger is not None and i > trigger + 200:
                break
    raise RuntimeError(f"course {course}: no traverse decided in the lag probe")


def course_stream(course: str, seed: int, noise: NoiseOptions, robot: RobotParams, random_phase: bool = False,
                  lag_s: float = 0.0) -> Stream:
    """Drive course ``course`` into its tee; the samples from arming to 1 s past contact loss.

    ``random_phase``: shorten the first tick by a random fraction so the
    contact loss falls anywhere inside a sample period; otherwise it falls on
    a sample boundary, as it does in the course missions (0.5 m at 0.05 m/s).
    """
    rng = np.random.default_rng([seed, ord(course)])
    approach_m = float(rng.uniform(0.2, 0.3))
    phase = float(rng.uniform(0.0, 1.0)) if random_phase else 1.0
    pipe = load_pipe(f"courses/{course}")
    sim = SimBackend(pipe, robot, SimOptions(seed=seed, noise=noise), control_torque_nm=TORQUE_NM)
    edge_m = _first_tee_m(pipe)
    arm_at_m = edge_m - approach_m
    samples: list[DetectorSample] = []
    cmd = Command(Mode.TORQUE, torque_nm=TORQUE_NM, wheel_speed_mps=SPEED_MPS)
    first = Command(Mode.TORQUE, torque_nm=TORQUE_NM, wheel_speed_mps=SPEED_MPS * max(phase, 1e-3))
    loss: float | None = None
    deadline = math.inf
    with sim:
        sim.send(first)
        sim.read()
        for _ in range(int((edge_m / SPEED_MPS + AFTER_LOSS_S) / sim.period_s) + 40):
            sim.send(cmd)
            frame = sim.read()
            if sim.plant.head_m >= arm_at_m:
                samples.append(_sample(frame, robot))
            losses = sim.ground_truth()["contact_losses"]
            if losses and loss is None:
                loss = float(losses[0]["t_s"])
                deadline = _deadline_s(sim, lag_s)
            if loss is not None and frame.t_s > loss + AFTER_LOSS_S:
                break
    return Stream(samples, loss, approach_m, deadline)


def _deadline_s(sim: SimBackend, lag_s: float) -> float:
    """This trial's deadline: the simulator's allowed travel at the true speed (wheel slip included)."""
    # evaluation only: the simulator's own traverse rule and ground truth (never seen by a detector)
    from airo_mission.backends.sim.traverse import allowed_travel_m

    span = sim.plant.active
    if span is None or span.cond is None:
        return math.inf
    drives = sim.ground_truth().get("wheel_slip") or [{"slip_fraction": 0.0}]
    true_speed = SPEED_MPS * (1.0 + float(drives[-1]["slip_fraction"]))
    return deadline_s(float(allowed_travel_m(span.cond)), true_speed, lag_s)


def _first_tee_m(pipe: Any) -> float:
    from airo_mission.mission.chainage import tee_spans

    tees = tee_spans(pipe)
    if not tees:
        raise ValueError("course has no tee")
    return tees[0].start_m


def straight_stream(length_m: float, seed: int, noise: NoiseOptions, robot: RobotParams) -> Stream:
    """An endless straight pipe driven for ``length_m``."""
    sim = SimBackend(None, robot, SimOptions(seed=seed, noise=noise), control_torque_nm=TORQUE_NM)
    cmd = Command(Mode.TORQUE, torque_nm=TORQUE_NM, wheel_speed_mps=SPEED_MPS)
    n = int(length_m / SPEED_MPS / sim.period_s)
    samples = []
    with sim:
        for _ in range(n):
            sim.send(cmd)
            samples.append(_sample(sim.read(), robot))
    return Stream(samples, None, length_m)


def first_trigger(det: Detector, samples: list[DetectorSample]) -> float | None:
    det.reset()
    for s in samples:
        if det.update(s) is not None:
            return s.t_s
    return None


def approach_false_triggers(det: Detector, stream: Stream, approach_m: float = SEARCH_M) -> tuple[int, int]:
    """(approaches with a trigger, approaches): the straight cut into consecutive approaches, each reset at its start."""
    if not stream.samples:
        return 0, 0
    start = stream.samples[0].odometry_m
    approaches = int((stream.samples[-1].odometry_m - start) / approach_m)
    hit: set[int] = set()
    current = -1
    for s in stream.samples:
        k = int((s.odometry_m - start) / approach_m)
        if k >= approaches:
            break
        if k != current:
            det.reset()
            current = k
        if k not in hit and det.update(s) is not None:
            hit.add(k)
    return len(hit), approaches


def false_triggers(det: Detector, stream: Stream) -> int:
    """Triggers on a straight pipe, armed in SEARCH_M windows and re-armed after each trigger."""
    count = 0
    det.reset()
    arm_m = stream.samples[0].odometry_m if stream.samples else 0.0
    for s in stream.samples:
        if s.odometry_m - arm_m >= SEARCH_M:
            det.reset()
            arm_m = s.odometry_m
        if det.update(s) is not None:
            count += 1
            det.reset()
            arm_m = s.odometry_m
    return count


def evaluate(
    det: Detector, courses: dict[str, list[Stream]], straight: list[Stream]
) -> dict[str, Any]:
    out: dict[str, Any] = {}
    rates = []
    for course, streams in courses.items():
        hits = 0
        early = 0
        lat: list[float] = []
        for st in streams:
            assert st.loss_t_s is not None
            t = first_trigger(det, st.samples)
            if t is None:
                continue
            latency = t - st.loss_t_s
            if latency < 0.0:
                early += 1
                continue
            lat.append(latency)
            if in_time(latency, st.deadline_s):
                hits += 1
        n = max(1, len(streams))
        rates.append(hits / n)
        out[course] = {
            "detect_rate": round(hits / n, 4),
            "deadline_s_median": round(statistics.median(st.deadline_s for st in streams), 4) if streams else None,
            "latency_s_median": round(statistics.median(lat), 4) if lat else None,
            "early_rate": round(early / n, 4),
        }
    dist = sum(s.distance_m for s in straight)
    fts = sum(false_triggers(det, s) for s in straight)
    per_approach = [approach_false_triggers(det, s) for s in straight]
    return {
        "courses": out,
        "min_detect_rate": round(min(rates), 4) if rates else None,
        "false_triggers_per_100m": round(100.0 * fts / dist, 3) if dist else None,
        "false_triggers_per_approach": rate(sum(h for h, _ in per_approach), sum(n for _, n in per_approach)),
        "straight_m": round(dist, 1),
    }


def streams_for(
    noise: NoiseOptions, trials: int, straight_m: float, robot: RobotParams, seed0: int, random_phase: bool = False,
    lags: dict[str, float] | None = None,
) -> tuple[dict[str, list[Stream]], list[Stream]]:
    lags = lags or {c: bend_lag_s(c, robot) for c in COURSES}
    courses = {
        c: [course_stream(c, seed0 + i, noise, robot, random_phase, lags[c]) for i in range(trials)] for c in COURSES
    }
    pieces = max(1, int(math.ceil(straight_m / 25.0)))
    straight = [straight_stream(straight_m / pieces, seed0 + 10_000 + i, noise, robot) for i in range(pieces)]
    return courses, straight


def oracle_statistic(pre: DetectorSample, post: list[DetectorSample], sigma_deg: float) -> tuple[float, float]:
    """(‖s‖/σ over both pots, over ψ2 alone) of the noise-free change ``post`` − ``pre``: the matched filter's mean."""
    e2 = sum((s.psi2_deg - pre.psi2_deg) ** 2 for s in post)
    e1 = sum((s.psi1_deg - pre.psi1_deg) ** 2 for s in post)
    return math.sqrt(e1 + e2) / sigma_deg, math.sqrt(e2) / sigma_deg


def oracle_detect_probability(snr: float, per_sample_alpha: float, samples: int) -> float:
    """P(detect) of one matched-filter test N(snr, 1) over ``samples`` window samples.

    A detector is credited when it triggers on any of the ``samples`` samples
    up to the deadline, each tested at ``per_sample_alpha``: it spends the
    window's level 1 − (1 − α)^n on them, and so may the oracle's one test
    (:func:`~airo_mission.detection.deadline.window_level`), not α alone.
    """
    if samples <= 0:
        return 0.0
    nd = statistics.NormalDist()
    z = nd.inv_cdf(1.0 - window_level(per_sample_alpha, samples))
    return nd.cdf(snr - z)


def oracle_bound(trials: int, robot: RobotParams, seed0: int, false_alarm_per_sample: float,
                 lags: dict[str, float]) -> dict[str, Any]:
    """The best any detector armed all approach could do by the deadline at a given per-sample false-alarm rate.

    An oracle that knows the exact noise-free transient of the trial (both
    potentiometers, its phase, the baseline) and the noise (white, 0.25° on
    each pot) tests the matched filter of the samples up to the trial's
    deadline (:func:`~airo_mission.detection.deadline.deadline_s`) after
    contact loss, at the level of the n samples it covers
    (:func:`oracle_detect_probability`). 2.5e-5 per sample is one false
    trigger per 100 m at 0.05 m/s. Averaged over the simulator's placement
    (phase) of each trial. A map-aware detector tests far fewer samples per
    approach, so its per-sample level may be higher: this bound does not bind it.
    """
    quiet = NoiseOptions(psi1_sigma_deg=0.0, psi2_sigma_deg=0.0, odometry_sigma_m_per_m=0.0)
    sigma = NoiseOptions().psi2_sigma_deg
    out: dict[str, Any] = {"false_alarm_per_sample": false_alarm_per_sample, "courses": {}}
    for c in COURSES:
        both, psi2 = [], []
        for i in range(trials):
            st = course_stream(c, seed0 + i, quiet, robot, lag_s=lags[c])
            assert st.loss_t_s is not None
            pre = [s for s in st.samples if s.t_s <= st.loss_t_s][-1]
            post = [s for s in st.samples if in_time(s.t_s - st.loss_t_s, st.deadline_s) and s.t_s > st.loss_t_s]
            snr_both, snr_psi2 = oracle_statistic(pre, post, sigma)
            both.append(oracle_detect_probability(snr_both, false_alarm_per_sample, len(post)))
            psi2.append(oracle_detect_probability(snr_psi2, false_alarm_per_sample, len(post)))
        out["courses"][c] = {"both_pots": round(statistics.fmean(both), 4), "psi2_only": round(statistics.fmean(psi2), 4)}
    return out


def _build(reg: Registry, name: str, params: dict[str, Any]) -> tuple[Detector, dict[str, Any]]:
    cls = reg.get(name)
    p = cls.Params.model_validate(params)
    return cls(p), p.model_dump()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=100, help="seeded trials per course (default 100)")
    ap.add_argument("--straight-m", type=float, default=200.0, help="straight pipe for false triggers [m]")
    ap.add_argument("--variant-trials", type=int, default=None, help="trials per course in the noise variants")
    ap.add_argument("--quick", action="store_true", help="few trials, short straight, few thresholds")
    ap.add_argument("--no-variants", action="store_true")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--plot", metavar="FILE", help="write the ROC plot (PNG)")
    args = ap.parse_args(argv)
    sweeps = SWEEPS
    if args.quick:
        args.trials = min(args.trials, 10)
        args.straight_m = min(args.straight_m, 10.0)
        sweeps = QUICK_SWEEPS
    vtrials = args.variant_trials or max(1, args.trials // 2)
    robot = robot_profile("airo-5.2")
    reg = Registry(DETECTORS, "detector")
    started = time.perf_counter()
    lags = {c: bend_lag_s(c, robot) for c in COURSES}
    courses, straight = streams_for(NoiseOptions(), args.trials, args.straight_m, robot, args.seed, lags=lags)
    sim_wall_s = time.perf_counter() - started
    detectors = []
    for name, (field, values) in sweeps.items():
        for v in values:
            det, params = _build(reg, name, {field: v})
            detectors.append({"name": name, "params": params, **evaluate(det, courses, straight)})
    doc: dict[str, Any] = {
        "detectors": detectors,
        "setup": {
            "trials_per_course": args.trials,
            "deadline": "allowed travel / true speed - one tick - bend lag (airo_mission.detection.deadline)",
            "speed_mps": SPEED_MPS,
            "torque_nm": TORQUE_NM,
            "approach_m": [0.2, 0.3],
            "search_m": SEARCH_M,
            "noise": NoiseOptions().model_dump(),
            "seed": args.seed,
        },
    }
    doc["bend_lag_s"] = lags
    doc["oracle_bound"] = oracle_bound(min(args.trials, 40), robot, args.seed, 2.5e-5, lags)
    if not args.no_variants:
        variants = []
        for vname, over in VARIANTS.items():
            noise = NoiseOptions(**over)
            vc, vs = (courses, straight) if not over else streams_for(
                noise, vtrials, args.straight_m / 2 if not args.quick else args.straight_m, robot, args.seed + 1, lags=lags
            )
            rows = []
            for name, params in VARIANT_CONFIGS:
                det, full = _build(reg, name, params)
                rows.append({"name": name, "params": full, **evaluate(det, vc, vs)})
            variants.append({"variant": vname, "noise": noise.model_dump(), "detectors": rows})
        doc["noise_variants"] = variants
    doc["wall_s"] = round(time.perf_counter() - started, 2)
    doc["stream_wall_s"] = round(sim_wall_s, 2)
    if args.plot:
        plot(doc, args.plot)
        doc["plot"] = args.plot
    json.dump(doc, sys.stdout, indent=1)
    sys.stdout.write("\n")
    return 0


def plot(doc: dict[str, Any], path: str) -> None:
    """ROC curves: course D, course H and the worst of the other eight, against false triggers per 100 m."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.4))
    colours = {"moving_average": "tab:red", "cusum": "tab:blue", "sea_torque": "tab:green"}
    others = [c for c in COURSES if c not in "DH"]
    for name in colours:
        rows = [d for d in doc["detectors"] if d["name"] == name]
        if not rows:
            continue
        fa = [max(d["false_triggers_per_100m"], 0.05) for d in rows]
        for ax, key in zip(axes, ("D", "H", None), strict=True):
            y = [
                min(d["courses"][c]["detect_rate"] for c in others) if key is None else d["courses"][key]["detect_rate"]
                for d in rows
            ]
            ax.plot(fa, y, "o-", color=colours[name], label=name)
            thr = [next(v for k, v in d["params"].items() if k.startswith("threshold")) for d in rows]
            for x, yy, t in zip(fa, y, thr, strict=True):
                ax.annotate(f"{t:g}", (x, yy), fontsize=7, xytext=(3, -9), textcoords="offset points")
    oracle = doc.get("oracle_bound", {}).get("courses", {})
    titles = ("course D", "course H", "worst of A, B, C, E, F, G, I, J")
    for ax, key, title in zip(axes, ("D", "H", None), titles, strict=True):
        if key in oracle:
            ax.axhline(oracle[key]["both_pots"], color="tab:green", ls="--", lw=1)
            ax.annotate("oracle bound at 1 / 100 m", (0.06, oracle[key]["both_pots"]), fontsize=7,
                        xytext=(0, 3), textcoords="offset points", color="tab:green")
        ax.set_xscale("log")
        ax.axvline(1.0, color="grey", ls=":", lw=1)
        ax.axhline(0.95, color="grey", ls=":", lw=1)
        ax.set_xlabel("false triggers per 100 m of straight pipe (0.05 = none seen)")
        ax.set_ylabel("detected in time (the simulator's deadline)")
        ax.set_title(title)
        ax.set_ylim(-0.02, 1.02)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower right")
    n = doc["setup"]["trials_per_course"]
    fig.suptitle(f"T-branch detectors on the simulator, default noise, {n} trials per course (labels: thresholds)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
