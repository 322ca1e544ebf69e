"""``airo-mission tune MISSION``: search the T-branch settings for the highest first-attempt rate.

Each candidate setting is a campaign of ``--trials`` dry-runs on the same
seeds as every other candidate (paired); Optuna's TPE sampler (seeded with
``--seed``) proposes the next; the best candidate with mission success ≥
``--min-success`` is written as a commented mission file (``-o``, default
``MISSION.tuned.yaml`` beside it) with a trade-off report (``--report``,
default beside the tuned mission: ``.md`` and a ``.png`` plot). Exit 0; 2
for invalid input; 130/143 when interrupted, after writing the best
candidate finished so far. docs/tuning.md has the rest.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from airo_mission.errors import ConfigError, MissionFileError
from airo_mission.exit_codes import ExitCode

__all__ = ["register", "run"]

_MAX_CANDIDATES = 10_000


def register(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "tune",
        help="search the T-branch settings (Optuna over campaigns) and write the tuned mission",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("file", metavar="MISSION", help="mission file with at least one tbranch step")
    p.add_argument("--trials", type=int, default=100, help="campaign trials per candidate (default 100)")
    p.add_argument("--n-candidates", type=int, default=30, metavar="K",
                   help="settings to try besides the mission as written (default 30)")
    p.add_argument("--budget-s", type=float, default=None, metavar="S",
                   help="stop starting candidates when the next would not finish within S seconds")
    p.add_argument("--seed", type=int, default=0, help="seed of the sampler and the campaigns, in [0, 2**63)")
    p.add_argument("--min-success", type=float, default=None, metavar="P",
                   help="mission success every tuned setting must keep (default 0.99)")
    p.add_argument("--no-confirm", action="store_true",
                   help="skip re-running the best candidate on fresh seeds")
    p.add_argument("--jobs", type=int, default=None, help="local worker processes (default and cap: CPU count)")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler, e.g. tcp://HOST:PORT")
    where.add_argument("--dask-local", action="store_true", help="a local Dask cluster on loopback (--jobs workers)")
    p.add_argument("-o", "--output", metavar="TUNED.yaml", help="tuned mission to write (default MISSION.tuned.yaml)")
    p.add_argument("--report", metavar="FILE", help="trade-off report, .md or .json; a .png plot beside it "
                   "(default TUNED.report.md)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON document on stdout")
    p.set_defaults(func=run)


def _paths(args: argparse.Namespace) -> tuple[Path, Path]:
    mission = Path(args.file)
    out = Path(args.output) if args.output else mission.with_name(f"{mission.stem}.tuned.yaml")
    if out.suffix.lower() not in (".yaml", ".yml"):
        raise ConfigError(f"-o {out}: a mission file ends in .yaml or .yml")
    report = Path(args.report) if args.report else out.with_name(f"{out.stem}.report.md")
    if report.suffix.lower() not in (".md", ".json"):
        raise ConfigError(f"--report {report}: the file name must end in .md or .json (the format follows it)")
    for option, path in (("-o", out), ("--report", report)):
        if path.is_dir():
            raise ConfigError(f"{option} {path}: is a directory; give a file name")
        parent = path.parent if str(path.parent) else Path(".")
        if not parent.is_dir():
            raise ConfigError(f"{option} {path}: the directory {parent} does not exist")
    if mission.exists() and out.exists() and out.resolve() == mission.resolve():
        raise ConfigError(f"-o {out}: is the mission being tuned; write the tuned mission to another file")
    return out, report


def _check_numbers(args: argparse.Namespace) -> float:
    from airo_mission.campaign.campaign import MAX_TRIALS
    from airo_mission.tune.objective import DEFAULT_MIN_SUCCESS
    from airo_mission.values import check_seed

    check_seed(args.seed)
    if not 1 <= args.trials <= MAX_TRIALS:
        raise ConfigError(f"--trials must be between 1 and {MAX_TRIALS}, got {args.trials}")
    if not 1 <= args.n_candidates <= _MAX_CANDIDATES:
        raise ConfigError(f"--n-candidates must be between 1 and {_MAX_CANDIDATES}, got {args.n_candidates}")
    if args.budget_s is not None and not (math.isfinite(args.budget_s) and args.budget_s > 0):
        raise ConfigError(f"--budget-s must be a positive number of seconds, got {args.budget_s:g}")
    min_success = DEFAULT_MIN_SUCCESS if args.min_success is None else args.min_success
    if not (math.isfinite(min_success) and 0.0 <= min_success <= 1.0):
        raise ConfigError(f"--min-success must be between 0 and 1, got {min_success:g}")
    return min_success


def _progress(candidate: Any, result: Any) -> None:
    from airo_mission.tune.space import describe

    s = candidate.score
    best = result.best
    t = f"{s.junction_time_s:.1f} s" if s.junction_time_s is not None else "-"
    print(
        f"tune: #{candidate.number}: first attempts {s.first_attempt_rate:.3f}, mission "
        f"{s.mission_success_rate:.3f}, {t}/junction ({candidate.wall_s:.1f} s) "
        f"best #{best.number if best else '-'}  [{describe(candidate.setting)}]",
        file=sys.stderr,
        flush=True,
    )


def _write(result: Any, out: Path, report: Path) -> dict[str, str]:
    """The tuned mission (validated where it is written) and the report, each atomically."""
    from airo_mission.mission.loader import load_mission_text
    from airo_mission.output_files import json_text, write_text_atomic
    from airo_mission.tune.report import (
        header_lines,
        markdown_report,
        plot_tradeoff,
        result_document,
    )
    from airo_mission.tune.writer import tuned_text

    best = result.best
    text, _, _ = tuned_text(result.mission, best.setting if best.number else {}, result.dims, header_lines(result))
    try:
        load_mission_text(text, str(out), out.parent)  # what we write must pass `airo-mission validate` there
    except MissionFileError as exc:
        first = exc.errors[0].format() if exc.errors else str(exc)
        raise ConfigError(f"-o {out}: the tuned mission would not validate there ({first}); "
                          "write it in the mission's folder") from None
    outputs = {"mission": str(out), "report": str(report), "plot": str(report.with_suffix(".png"))}
    write_text_atomic(out, text)
    if report.suffix.lower() == ".json":
        write_text_atomic(report, json_text(result_document(result, outputs)) + "\n")
    else:
        write_text_atomic(report, markdown_report(result))
    plot_tradeoff(result, outputs["plot"])
    return outputs


def _summary_lines(result: Any, outputs: dict[str, str] | None) -> list[str]:
    from airo_mission.tune.report import header_lines

    if result.best is None:
        return ["tune: no candidate finished; nothing written"]
    lines = [f"tune: {line}" for line in header_lines(result)]
    for ch in result.best.changes:
        where = "mission" if ch.step_index is None else f"step {ch.step_index}"
        lines.append(f"tune:   {where} {ch.key}: {ch.old} -> {ch.new}")
    if outputs:
        lines.append(f"tune: wrote {outputs['mission']}, {outputs['report']} and {outputs['plot']}")
    return lines


def run(args: argparse.Namespace) -> int:
    from airo_mission.campaign.executors import cap_jobs, make_executor
    from airo_mission.engine.signals import StopRequest, stop_on_signals
    from airo_mission.mission.loader import load_mission
    from airo_mission.output_files import json_text
    from airo_mission.tune.report import result_document
    from airo_mission.tune.search import check_tunable, run_tuning

    min_success = _check_numbers(args)
    out, report = _paths(args)
    jobs, note = cap_jobs(args.jobs)
    loaded = load_mission(args.file)
    check_tunable(loaded, args.file)
    if note:
        print(f"airo-mission: note: {note}", file=sys.stderr)
    stop = StopRequest()
    with stop_on_signals(stop, raise_at_once=True), make_executor(jobs, args.scheduler, args.dask_local) as ex:
        result = run_tuning(
            loaded,
            n_candidates=args.n_candidates,
            trials=args.trials,
            seed=args.seed,
            executor=ex,
            budget_s=args.budget_s,
            min_success=min_success,
            stop=stop,
            confirm=not args.no_confirm,
            on_candidate=None if args.json else _progress,
        )
    outputs = _write(result, out, report) if result.best is not None else None
    if args.json:
        print(json_text(result_document(result, outputs)))
    else:
        print("\n".join(_summary_lines(result, outputs)))
    if result.stopped_by == "interrupted":
        kept = "the best finished candidate written" if outputs else "nothing written"
        print(f"airo-mission: tune interrupted after {len(result.candidates)} candidates: {kept}", file=sys.stderr)
        return stop.exit_code
    return int(ExitCode.OK)
