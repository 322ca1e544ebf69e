"""The trade-off report: first-attempt rate against time per junction, every candidate, with intervals.

The JSON document is also what ``tune --json`` prints; the Markdown table
and the PNG plot are for a reader. A faster setting that fails more often
and a slower one that passes first time are both visible: the tuner picks by
first-attempt rate (with mission success ≥ the floor), the report shows
what that choice costs in time.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from airo_mission.escaping import markdown
from airo_mission.output_files import save_figure_atomic
from airo_mission.tune.search import Candidate, TuneResult
from airo_mission.tune.space import Dimension, describe

__all__ = ["result_document", "markdown_report", "plot_tradeoff", "header_lines"]


def _fmt_ci(ci: Any, digits: int = 3) -> str:
    return f"[{ci[0]:.{digits}f}, {ci[1]:.{digits}f}]" if ci else "-"


def _candidate_entry(c: Candidate, result: TuneResult) -> dict[str, Any]:
    return {
        "number": c.number,
        "setting": c.setting,
        "changes": [
            {"step": ch.step_index, "key": ch.key, "old": ch.old, "new": ch.new} for ch in c.changes
        ],
        "wall_time_s": c.wall_s,
        "error": c.error,
        **c.score.as_dict(result.min_success),
    }


def _dimension_entry(dim: Dimension, result: TuneResult) -> dict[str, Any]:
    """One searched setting with its bounds for this mission (ω: a fraction of joint speed / α)."""
    if dim.kind == "choice":
        return {"name": dim.name, "choices": list(dim.choices)}
    low, high = dim.bounds(result.limits)
    return {"name": dim.name, "low": low, "high": high, "step": dim.step, "log": dim.kind == "log",
            "detector": dim.detector}


def result_document(result: TuneResult, outputs: dict[str, str] | None = None) -> dict[str, Any]:
    """The machine-readable summary (``tune --json``, ``--report FILE.json``)."""
    best = result.best
    baseline = result.baseline
    doc: dict[str, Any] = {
        "mission": result.mission.path,
        "name": result.mission.mission.name,
        "seed": result.seed,
        "trials": result.trials,
        "min_mission_success": result.min_success,
        "objective": "max first_attempt_rate subject to mission_success_rate >= min_mission_success",
        "searched": [d.name for d in result.dims],
        "space": [_dimension_entry(d, result) for d in result.dims],
        "limits": dataclasses.asdict(result.limits),
        "candidates_run": len(result.candidates),
        "stopped_by": result.stopped_by,
        "partial": result.stopped_by == "interrupted",
        "wall_time_s": result.wall_s,
        "baseline": _candidate_entry(baseline, result) if baseline else None,
        "best": _candidate_entry(best, result) if best else None,
        "confirmation": (
            {"seed": result.confirmation_seed, **result.confirmation.as_dict(result.min_success)}
            if result.confirmation is not None
            else None
        ),
        "candidates": [_candidate_entry(c, result) for c in result.candidates],
    }
    if outputs:
        doc["outputs"] = outputs
    return doc


def header_lines(result: TuneResult) -> list[str]:
    """The comment block the tuned mission starts its first T-branch step with."""
    best = result.best
    assert best is not None
    s = best.score
    lines = [
        f"airo-mission tune (seed {result.seed}, {result.trials} trials per candidate, "
        f"{len(result.candidates)} candidates, stopped by {result.stopped_by}):",
        f"first attempts {s.first_attempt_rate:.3f} {_fmt_ci(s.first_attempt_ci)} "
        f"({s.first_ok}/{s.steps_n}, Wilson 95%), mission success {s.mission_success_rate:.3f} "
        f"{_fmt_ci(s.mission_success_ci)}",
    ]
    if result.confirmation is not None:
        c = result.confirmation
        lines.append(
            f"on fresh seeds (campaign seed {result.confirmation_seed}): first attempts "
            f"{c.first_attempt_rate:.3f} {_fmt_ci(c.first_attempt_ci)}, mission success "
            f"{c.mission_success_rate:.3f}"
        )
    base = result.baseline
    if base is not None and base.number != best.number:
        b = base.score
        lines.append(
            f"as written before: first attempts {b.first_attempt_rate:.3f} {_fmt_ci(b.first_attempt_ci)}, "
            f"mission success {b.mission_success_rate:.3f}"
        )
    if best.number == 0:
        lines.append("no candidate beat the mission as written: nothing changed")
    else:
        lines.append("keys marked 'tune:' were changed by the tuner (docs/tuning.md)")
    return lines


def markdown_report(result: TuneResult) -> str:
    """The trade-off as a Markdown document: summary, then one row per candidate (best first)."""
    from airo_mission.tune.objective import rank_key

    best = result.best
    out = [f"# Tuning {result.mission.mission.name} ({result.mission.path})", ""]
    out += [f"- {line}" for line in (header_lines(result) if best else ["no candidate finished"])]
    out += [
        f"- searched: {', '.join(d.name for d in result.dims)}",
        f"- objective: highest first-attempt rate with mission success >= {result.min_success:g} "
        "(point estimate); ties: shorter time per junction",
        f"- wall time {result.wall_s:.1f} s",
        "",
        "| # | first attempt | 95% CI | mission | 95% CI | s / junction | 95% CI | ok | failed trials by cause | setting |",
        "|---:|---:|---|---:|---|---:|---|:---:|---|---|",
    ]
    ranked = sorted(result.candidates, key=lambda c: rank_key(c.score, result.min_success, c.number))
    for c in ranked:
        s = c.score
        t = f"{s.junction_time_s:.1f}" if s.junction_time_s is not None else "-"
        mark = "yes" if s.feasible(result.min_success) else "no"
        name = f"**{c.number}**" if best is not None and c.number == best.number else str(c.number)
        out.append(
            f"| {name} | {s.first_attempt_rate:.3f} | {_fmt_ci(s.first_attempt_ci)} | "
            f"{s.mission_success_rate:.3f} | {_fmt_ci(s.mission_success_ci)} | {t} | "
            f"{_fmt_ci(s.junction_time_ci, 1)} | {mark} | {_causes(s.failures) or '-'} | {describe(c.setting)}"
            + (f" (invalid: {c.error})" if c.error else "") + " |"
        )
    out += [
        "",
        "Candidate 0 is the mission as written. `ok`: mission success meets the floor. "
        "Every candidate ran the same trial seeds (paired), so differences come from the settings. "
        "s / junction: mean duration of a branch turn, retries included (normal-approximation interval). "
        "first attempt: branch turns only, tees passed straight apart (docs/campaigns.md, \"Per junction\").",
        "",
    ]
    shown = {c.number: c for c in (result.baseline, best) if c is not None}
    for c in shown.values():
        out += junction_table(c)
    return "\n".join(out)


def _causes(counts: Any) -> str:
    """``late_trigger 3, traction 1``: the non-zero counts by cause."""
    return ", ".join(f"{k} {v}" for k, v in (counts or {}).items() if v)


def junction_table(c: Candidate) -> list[str]:
    """Candidate ``c``'s T-branch steps, one row each, with the cause of every failed attempt."""
    from airo_mission.campaign.report import junction_label

    if not c.score.junctions:
        return []
    out = [f"## Per junction, candidate {c.number}{' (as written)' if c.number == 0 else ''}", "",
           "| T-branch step | first attempt | 95% CI | mean attempts | failed attempts | their causes |",
           "|---|---:|---|---:|---:|---|"]
    for row in c.score.junctions:
        rate = row["first_attempt_rate"]
        out.append(
            f"| {markdown(junction_label(row))} | {'-' if rate is None else f'{rate:.3f}'} | "
            f"{_fmt_ci(row['first_attempt_ci'])} | {row['mean_attempts']:.2f} | {row['failed_attempts']} | "
            f"{_causes(row['attempt_causes']) or '-'} |"
        )
    return [*out, ""]


def plot_tradeoff(result: TuneResult, path: str | Path) -> Path:
    """First-attempt rate (Wilson interval) against time per junction, feasible candidates filled."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.5, 5.0), dpi=110)
    ax = fig.subplots()
    best = result.best
    for c in result.candidates:
        s = c.score
        if s.junction_time_s is None:
            continue
        lo, hi = s.first_attempt_ci
        t_lo, t_hi = s.junction_time_ci or (s.junction_time_s, s.junction_time_s)
        feasible = s.feasible(result.min_success)
        color = "tab:red" if best is not None and c.number == best.number else (
            "tab:grey" if c.number == 0 else "tab:blue")
        ax.errorbar(
            s.junction_time_s, s.first_attempt_rate,
            yerr=[[s.first_attempt_rate - lo], [hi - s.first_attempt_rate]],
            xerr=[[s.junction_time_s - t_lo], [t_hi - s.junction_time_s]],
            fmt="o", color=color, mfc=color if feasible else "white", ms=6, capsize=2, lw=0.8,
        )
        if c.number == 0 or (best is not None and c.number == best.number):
            ax.annotate("as written" if c.number == 0 else f"best (#{c.number})",
                        (s.junction_time_s, s.first_attempt_rate), textcoords="offset points", xytext=(6, 6))
    ax.set_xlabel("time per junction [s] (mean, 95% CI)")
    ax.set_ylabel("first-attempt rate (Wilson 95%)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title(
        f"{result.mission.mission.name}: {len(result.candidates)} candidates x {result.trials} trials "
        f"(filled: mission success >= {result.min_success:g})",
        fontsize=9,
    )
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return save_figure_atomic(fig, path)
