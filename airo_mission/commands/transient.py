"""``airo-mission transient``: the T-branch contact-loss response (n3(t), Δθ3, Δψ2).

Robot engineers ask "what does this spring or this rubber do to T-branch
detection?": ``--set`` changes parameters by name (each within its physical
range, :func:`airo_mission.parameter_ranges.parameter_range`), ``--sweep`` runs one
parameter over several values, ``--plot FILE.png|.pdf|.svg`` draws n3(t), Δθ3
and Δψ2 like the paper's Figs 7-9, ``--json`` prints one JSON document
(strict JSON: a non-finite number would be null, never NaN).
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from airo_mission.errors import ConfigError
from airo_mission.output_files import check_figure_path, json_text
from airo_mission.parameter_ranges import check_parameter_range, check_parameter_ranges
from airo_mission.values import parse_number_list

__all__ = ["register", "run"]

_INPUT_NAMES = ("gamma_deg", "torque_nm", "gravity_scale")


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "transient",
        help="contact-loss response at a T-branch (n3(t), Δθ3, Δψ2)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--gamma-deg", type=float, default=0.0, help="pipe tilt γ of eq. (7) [deg] (default 0)")
    p.add_argument("--torque-nm", type=float, default=-1.0, help="middle-joint torque τ3d [Nm] (default -1)")
    p.add_argument("--set", dest="sets", action="append", metavar="NAME=VALUE", help="robot parameter override (repeatable)")
    p.add_argument("--sweep", metavar="NAME=V1,V2,...", help="run once per value of one parameter (or gamma_deg)")
    p.add_argument("--reading", choices=("held", "swinging"), default="held", help="reading of eqs 9-11 (docs/simulator.md)")
    p.add_argument("--t-end-s", type=float, default=1.0, help="length of the simulated response [s]")
    p.add_argument("--plot", metavar="FILE", help="write n3(t), Δθ3 and Δψ2 plots to FILE.png, .pdf or .svg")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from airo_mission.robot.params import RobotParams, apply_overrides, parse_set_options

    _check_arguments(args)
    sets = check_parameter_ranges(parse_set_options(args.sets))
    inputs = {"gamma_deg": args.gamma_deg, "torque_nm": args.torque_nm, "gravity_scale": 1.0}
    for name in _INPUT_NAMES:
        if name in sets:
            inputs[name] = sets.pop(name)
    base = apply_overrides(RobotParams(), sets)
    sweep = _sweep(args.sweep, base)
    runs, robots = _reports(args, inputs, base, sweep)
    if args.plot:
        from airo_mission.commands.transient_plot import plot_transient

        plot_transient(list(zip(runs, robots, strict=True)), args.plot, sweep[0][0] if sweep else "")
    doc: dict[str, Any] = {"runs": runs} if sweep else runs[0]
    if args.json:
        sys.stdout.write(json_text(doc, indent=None) + "\n")
        return 0
    for rep in runs:
        label = f"{rep['params']['sweep']['name']}={rep['params']['sweep']['value']:g}: " if sweep else ""
        print(
            f"{label}n3 {rep['n3_initial_N']:.2f} N → {rep['n3_at_0_2s_N']:.2f} N at 0.2 s → "
            f"{rep['n3_final_N']:.2f} N; Δθ3 = {rep['delta_theta3_deg']:.3f}°, Δψ2 = {rep['delta_psi2_deg']:.3f}°"
        )
    if args.plot:
        print(f"plot written to {args.plot}")
    return 0


def _check_arguments(args: argparse.Namespace) -> None:
    """One-line errors for the ranges of the command's own options."""
    if not (0.0 < args.t_end_s <= 30.0) or not math.isfinite(args.gamma_deg) or not math.isfinite(args.torque_nm):
        raise ConfigError("--t-end-s must be in (0, 30] and --gamma-deg/--torque-nm finite")
    check_parameter_range("gamma_deg", args.gamma_deg, "--gamma-deg")
    check_parameter_range("torque_nm", args.torque_nm, "--torque-nm")
    if args.plot:
        check_figure_path(args.plot)


def _sweep(text: str | None, base: Any) -> list[tuple[str, float]]:
    """``--sweep NAME=V1,V2,...`` as (name, value) pairs, every value range-checked, the name known."""
    from airo_mission.robot.params import apply_overrides

    if not text:
        return []
    name, values = parse_number_list(text)
    for value in values:
        check_parameter_range(name, value, "--sweep")
    if name not in _INPUT_NAMES:
        apply_overrides(base, {name: values[0]})  # unknown names fail here, with a suggestion
    return [(name, v) for v in values]


def _reports(
    args: argparse.Namespace, inputs: dict[str, float], base: Any, sweep: list[tuple[str, float]]
) -> tuple[list[dict[str, Any]], list[Any]]:
    """One transient report per sweep value (one without a sweep), with the robot each was computed for."""
    from airo_mission.backends.sim.contact_loss import ContactLossInputs
    from airo_mission.backends.sim.transient import transient_report
    from airo_mission.robot.params import apply_overrides

    runs: list[dict[str, Any]] = []
    robots = []
    for name, value in sweep or [("", 0.0)]:
        inp = dict(inputs)
        robot = base
        if name in _INPUT_NAMES:
            inp[name] = value
        elif name:
            robot = apply_overrides(base, {name: value})
        rep = transient_report(robot, ContactLossInputs(reading=args.reading, **inp), t_end_s=args.t_end_s)
        if name:
            rep["params"]["sweep"] = {"name": name, "value": value}
        runs.append(rep)
        robots.append(robot)
    return runs, robots
