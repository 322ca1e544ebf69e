"""ROC benchmark of the T-branch detectors on the simulator (issue 7).

For every course A-J and every seeded trial the simulator backend is driven
directly in torque mode (τ3d = −1 Nm, 0.05 m/s) towards the junction; the
detector is armed ``approach`` = 0.2-0.3 m before it (uniform, as in the
paper's experiments) and the first tick is shortened by a random fraction so
that the contact loss falls anywhere inside a 50 ms sample. Because the
robot never switches mode here, one sensor stream serves every detector
configuration: each is fed the same frames. A trial is *detected* when the
first trigger comes 0 ≤ latency ≤ 0.2 s after the true contact loss
(``SimBackend.ground_truth()``); a trigger before it is an early (false)
trigger. False triggers per 100 m come from an endless straight pipe
(``SimBackend(pipe=None)``) under the same noise, the detector armed in
windows of ``search_m`` = 0.5 m (the tbranch step's default search length)
and re-armed after every trigger.

Prints one JSON document: ``{"detectors": [{"name", "params", "courses": {"A":
{"detect_rate", "latency_s_median", "early_rate"}, ...}, "false_triggers_per_100m",
"min_detect_rate"}], "noise_variants": [...], ...}``. ``--plot FILE`` draws the
curves (docs/detection-roc.png).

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
from typing import Any

import numpy as np

from airo_mission.backends.base import Command, Mode
from airo_mission.backends.sim.backend import SimBackend
from airo_mission.detection.base import Detector, DetectorSample
from airo_mission.mission.loader import load_pipe
from airo_mission.mission.model import NoiseOptions, SimOptions
from airo_mission.registry import DETECTORS, Registry
from airo_mission.robot.params import RobotParams, robot_profile
from airo_mission.robot.sensing import tau3_nm

COURSES = "ABCDEFGHIJ"
WINDOW_S = 0.2
SPEED_MPS = 0.05
TORQUE_NM = -1.0
SEARCH_M = 0.5
AFTER_LOSS_S = 1.0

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
    window_s: float = math.inf
    """How late after contact loss a switch still takes the exit (the simulator's traverse window)."""


def _sample(frame: Any, robot: RobotParams) -> DetectorSample:
    return DetectorSample(
        frame.t_s, frame.psi1_deg, frame.psi2_deg, tau3_nm(frame.psi1_deg, frame.psi2_deg, robot), frame.odometry_m
    )


def course_stream(course: str, seed: int, noise: NoiseOptions, robot: RobotParams, random_phase: bool = False) -> Stream:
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
    window_s = math.inf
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
                window_s = _traverse_window_s(sim, losses[0])
            if loss is not None and frame.t_s > loss + AFTER_LOSS_S:
                break
    return Stream(samples, loss, approach_m, window_s)


def _traverse_window_s(sim: SimBackend, loss: dict[str, Any]) -> float:
    """How long after contact loss a switch still takes the exit, in this simulator (inf if unknown)."""
    if "window_s" in loss:
        return float(loss["window_s"])
    try:  # evaluation only: the simulator's own traverse rule (never used by a detector)
        from airo_mission.backends.sim.traverse import allowed_travel_m

        span = sim.plant.active
        return float(allowed_travel_m(span.cond)) / SPEED_MPS if span is not None and span.cond is not None else math.inf
    except (ImportError, AttributeError):
        return math.inf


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
        in_window = 0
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
            if latency <= WINDOW_S + 1e-9:
                hits += 1
            if latency <= st.window_s + 1e-9:
                in_window += 1
        n = max(1, len(streams))
        rates.append(hits / n)
        out[course] = {
            "detect_rate": round(hits / n, 4),
            "latency_s_median": round(statistics.median(lat), 4) if lat else None,
            "early_rate": round(early / n, 4),
            "detect_rate_in_traverse_window": round(in_window / n, 4),
        }
    dist = sum(s.distance_m for s in straight)
    fts = sum(false_triggers(det, s) for s in straight)
    return {
        "courses": out,
        "min_detect_rate": round(min(rates), 4) if rates else None,
        "false_triggers_per_100m": round(100.0 * fts / dist, 3) if dist else None,
        "straight_m": round(dist, 1),
    }


def streams_for(
    noise: NoiseOptions, trials: int, straight_m: float, robot: RobotParams, seed0: int, random_phase: bool = False
) -> tuple[dict[str, list[Stream]], list[Stream]]:
    courses = {c: [course_stream(c, seed0 + i, noise, robot, random_phase) for i in range(trials)] for c in COURSES}
    pieces = max(1, int(math.ceil(straight_m / 25.0)))
    straight = [straight_stream(straight_m / pieces, seed0 + 10_000 + i, noise, robot) for i in range(pieces)]
    return courses, straight


def oracle_bound(trials: int, robot: RobotParams, seed0: int, false_alarm_per_sample: float) -> dict[str, Any]:
    """The best any detector could do within WINDOW_S at a given per-sample false-alarm rate.

    An oracle that knows the exact noise-free transient of the trial (both
    potentiometers, its phase, the baseline) and the noise (white, 0.25° on
    each pot) tests the matched filter of the samples up to WINDOW_S after
    contact loss: its statistic is N(‖s‖/σ, 1), so it detects with
    probability Φ(‖s‖/σ − z), z the threshold giving ``false_alarm_per_sample``
    (2.5e-5 ≈ one false trigger per 100 m at 0.05 m/s). Averaged over the
    simulator's placement (phase) of each trial.
    """
    nd = statistics.NormalDist()
    z = nd.inv_cdf(1.0 - false_alarm_per_sample)
    quiet = NoiseOptions(psi1_sigma_deg=0.0, psi2_sigma_deg=0.0, odometry_sigma_m_per_m=0.0)
    sigma = NoiseOptions().psi2_sigma_deg
    out: dict[str, Any] = {"false_alarm_per_sample": false_alarm_per_sample, "threshold_sigma": round(z, 3), "courses": {}}
    for c in COURSES:
        both, psi2 = [], []
        for i in range(trials):
            st = course_stream(c, seed0 + i, quiet, robot)
            assert st.loss_t_s is not None
            pre = [s for s in st.samples if s.t_s <= st.loss_t_s][-1]
            post = [s for s in st.samples if 0.0 < s.t_s - st.loss_t_s <= WINDOW_S + 1e-9]
            e2 = sum((s.psi2_deg - pre.psi2_deg) ** 2 for s in post)
            e1 = sum((s.psi1_deg - pre.psi1_deg) ** 2 for s in post)
            both.append(nd.cdf(math.sqrt(e1 + e2) / sigma - z))
            psi2.append(nd.cdf(math.sqrt(e2) / sigma - z))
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
    courses, straight = streams_for(NoiseOptions(), args.trials, args.straight_m, robot, args.seed)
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
            "window_s": WINDOW_S,
            "speed_mps": SPEED_MPS,
            "torque_nm": TORQUE_NM,
            "approach_m": [0.2, 0.3],
            "search_m": SEARCH_M,
            "noise": NoiseOptions().model_dump(),
            "seed": args.seed,
        },
    }
    doc["oracle_bound"] = oracle_bound(min(args.trials, 40), robot, args.seed, 2.5e-5)
    if not args.no_variants:
        variants = []
        for vname, over in VARIANTS.items():
            noise = NoiseOptions(**over)
            vc, vs = (courses, straight) if not over else streams_for(
                noise, vtrials, args.straight_m / 2 if not args.quick else args.straight_m, robot, args.seed + 1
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
        ax.set_ylabel(f"detected within {WINDOW_S} s of contact loss")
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
