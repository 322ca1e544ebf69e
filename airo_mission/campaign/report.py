"""Human output of a campaign: a text table and PNG plots (matplotlib, Agg, no display).

Both read only the campaign's JSON document, so a saved ``campaign.json`` can
be re-plotted later without re-running a trial.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from airo_mission.output_files import save_figure_atomic
from airo_mission.printable import printable

__all__ = ["format_table", "format_failures", "format_sweep_table", "plot_campaign", "plot_sweep", "plot_document",
           "LEGEND", "COLUMNS", "MAX_LISTED_FAILURES"]

#: What each short column of the table means (printed under it; docs/campaigns.md has the same list).
COLUMNS = (
    ("1st attempt", "branch turns passed on their first attempt, of turns attempted (tees passed straight apart)"),
    ("95% CI", "the Wilson 95% interval of the first-attempt rate"),
    ("per att.", "passes out of all attempts, retries included (how Table III counts)"),
    ("mission", "trials whose mission completed (with the retries it allows)"),
    ("attempts", "mean attempts per branch turn"),
    ("lat. ms", "median time from the true contact loss to the trigger [ms]"),
    ("p95", "95th percentile of that latency [ms]"),
    ("false", "false triggers: fired before the head reached the junction"),
    ("undet.", "true contact losses the detector never answered (not the missed_junction cause)"),
    ("trav.f", "traverses the simulator judged failed (late, false trigger or traction)"),
)
LEGEND = "columns (counts are totals over all trials):\n" + "\n".join(
    f"  {short:<11} = {meaning}" for short, meaning in COLUMNS
) + ("\n  junction rows: each T-branch step on its own (exit, the tee's chainage by the pipe map), "
     "its first-attempt rate, mean attempts and the cause of every failed attempt")

#: Failing trials listed per mission in the text table (``--json`` lists them all).
MAX_LISTED_FAILURES = 10


def _pct(x: float | None) -> str:
    return "   -  " if x is None else f"{100 * x:5.1f}%"


def _ci(ci: list[float] | None) -> str:
    return "[  -  ,   -  ]" if not ci else f"[{100 * ci[0]:5.1f},{100 * ci[1]:5.1f}]"


def _ms(x: float | None) -> str:
    return "   -" if x is None else f"{1000 * x:4.0f}"


def format_table(doc: Mapping[str, Any]) -> str:
    """The missions of a campaign, one line each, rates with their Wilson 95% intervals."""
    camp = doc["campaign"]
    partial = " (PARTIAL: interrupted, finished trials only)" if doc.get("partial") else ""
    lines = [
        f"campaign: {camp['trials']} trials per mission, seed {camp['seed']}, "
        f"{camp.get('executor', '?')}, {camp.get('wall_time_s', 0):.1f} s wall{partial}",
        f"{'mission':<20} {'1st attempt':>7} {'95% CI':>14} {'per att.':>8} {'mission':>7} "
        f"{'attempts':>8} {'lat. ms':>7} {'p95':>5} {'false':>5} {'undet.':>6} {'trav.f':>6}",
    ]
    for m in doc["missions"]:
        lat = m["latency_s"]
        mean_att = "-" if m["mean_attempts"] is None else f"{m['mean_attempts']:.2f}"
        lines.append(
            f"{printable(m['name'])[:20]:<20} {_pct(m['first_attempt_rate']):>11} {_ci(m['first_attempt_ci']):>14} "
            f"{_pct(m.get('per_attempt_rate')):>8} {_pct(m['mission_success_rate']):>7} "
            f"{mean_att:>8} {_ms(lat['median']):>7} {_ms(lat['p95']):>5} "
            f"{m['false_triggers']:>5} {m['undetected_junctions']:>6} {m['traverse_failures']:>6}"
        )
        lines += junction_lines(m)
    lines.append(format_failures(doc))
    lines.append(LEGEND)
    return "\n".join(lines)


def _causes(counts: Mapping[str, int] | None) -> str:
    return ", ".join(f"{c} {n}" for c, n in (counts or {}).items() if n) or "none"


def junction_label(row: Mapping[str, Any]) -> str:
    """``step 7 (T3) branch at 39.94 m`` / ``step 1 main, passed straight at 12.00 m``: one T-branch step."""
    name = f" ({printable(row['name'])})" if row.get("name") else ""
    how = " main, passed straight" if row.get("passed_straight") else f" {row.get('exit') or '?'}"
    where = f" at {row['chainage_m']:.2f} m" if isinstance(row.get("chainage_m"), int | float) else ""
    return f"step {row['step_index']}{name}{how}{where}"


def junction_lines(m: Mapping[str, Any]) -> list[str]:
    """One line per T-branch step: rate with interval, attempts, and the causes of its failed attempts."""
    lines = []
    for row in m.get("tbranch_steps") or []:
        lines.append(
            f"    {junction_label(row)}: 1st attempt {_pct(row['first_attempt_rate']).strip()} "
            f"{_ci(row['first_attempt_ci'])}, attempts {row['mean_attempts']:.2f}; "
            f"failed attempts {row.get('failed_attempts', 0)} ({_causes(row.get('attempt_causes'))}); "
            f"failed first attempts {row.get('failed_first_attempts', 0)} ({_causes(row.get('first_attempt_causes'))})"
        )
    return lines


def format_failures(doc: Mapping[str, Any]) -> str:
    """Failed trials of each mission by cause, and the first few with the command that reproduces each."""
    lines = ["failures by cause:"]
    for m in doc["missions"]:
        failing = m.get("failing_trials") or []
        name = printable(m["name"])
        if not failing:
            lines.append(f"  {name}: none")
            continue
        causes = ", ".join(f"{c} {n}" for c, n in (m.get("failures") or {}).items() if n)
        lines.append(f"  {name}: {len(failing)} of {m.get('trials_finished', '?')} trials failed: {causes}")
        for f in failing[:MAX_LISTED_FAILURES]:
            how = f.get("reproduce") or f"dry-run --seed {f['seed']}"
            lines.append(f"    trial {f['trial']}: {f['result']}, {f['cause']}; reproduce: {printable(how)}")
        if len(failing) > MAX_LISTED_FAILURES:
            lines.append(f"    ... and {len(failing) - MAX_LISTED_FAILURES} more (--json lists every one)")
    return "\n".join(lines)


def format_sweep_table(doc: Mapping[str, Any]) -> str:
    """First-attempt and mission success against the swept value, per mission."""
    sweep = doc["sweep"]
    lines = [f"sweep over {sweep['name']} ({sweep['kind']})"]
    for m in sweep["missions"]:
        lines.append(f"  {printable(m['name'])}")
        lines.append(f"    {sweep['name'][:28]:>28} {'1st attempt':>11} {'95% CI':>14} {'mission':>7} {'attempts':>8}")
        for p in m["points"]:
            mean_att = "-" if p["mean_attempts"] is None else f"{p['mean_attempts']:.2f}"
            lines.append(
                f"    {p['value']:>28g} {_pct(p['first_attempt_rate']):>11} "
                f"{_ci(p['first_attempt_ci']):>14} {_pct(p['mission_success_rate']):>7} {mean_att:>8}"
            )
    return "\n".join(lines)


def _figure(width_in: float, height_in: float) -> Any:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=120)
    FigureCanvasAgg(fig)
    return fig


def _err(rate: float | None, ci: list[float] | None) -> tuple[float, float, float]:
    if rate is None or not ci:
        return (float("nan"), 0.0, 0.0)
    return (100 * rate, 100 * (rate - ci[0]), 100 * (ci[1] - rate))


def _plot_reference(
    ax: Any, missions: Sequence[Mapping[str, Any]], xs: list[int],
    reference: Mapping[str, float | tuple[float, float, float]], label: str,
) -> None:
    """The reference rates beside the bars (diamonds, shifted right), in percent; a mission without one has none.

    Apart from :func:`plot_campaign` to keep its complexity under the project's bound (issue 24).
    """
    # A reference is a rate, or (rate, low, high) with its own interval.
    ref = [reference.get(m["name"]) for m in missions]
    pts = [(r, r, r) if isinstance(r, float | int) else r for r in ref]
    ys_pct = [100 * p[0] if p is not None else float("nan") for p in pts]
    lo_pct = [100 * (p[0] - p[1]) if p is not None else 0.0 for p in pts]
    hi_pct = [100 * (p[2] - p[0]) if p is not None else 0.0 for p in pts]
    offset = [x + 0.25 for x in xs]
    ax.errorbar(offset, ys_pct, yerr=[lo_pct, hi_pct], fmt="D", color="#c44e52", capsize=3, label=label)


def plot_campaign(
    doc: Mapping[str, Any],
    path: str | Path,
    *,
    reference: Mapping[str, float | tuple[float, float, float]] | None = None,
    reference_label: str = "reference",
) -> Path:
    """Bars of first-attempt rate per mission with Wilson 95% intervals (and a reference)."""
    missions = doc["missions"]
    fig = _figure(max(5.0, 0.7 * len(missions) + 2.0), 4.0)
    ax = fig.add_subplot(1, 1, 1)
    xs = list(range(len(missions)))
    vals = [_err(m["first_attempt_rate"], m["first_attempt_ci"]) for m in missions]
    ax.bar(
        xs,
        [v[0] for v in vals],
        yerr=[[v[1] for v in vals], [v[2] for v in vals]],
        capsize=4,
        color="#4c72b0",
        label="simulated, first attempt (95% Wilson)",
    )
    if reference:
        _plot_reference(ax, missions, xs, reference, reference_label)
    ax.set_xticks(xs, [m["name"] for m in missions], rotation=30, ha="right")
    ax.set_ylim(0, 105)
    ax.set_ylabel("T-branch success [%]")
    ax.set_title(f"{doc['campaign']['trials']} trials per mission, seed {doc['campaign']['seed']}")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.28), ncol=2, fontsize=8, frameon=False)
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    return save_figure_atomic(fig, path, bbox_inches="tight")


def plot_sweep(doc: Mapping[str, Any], path: str | Path) -> Path:
    """First-attempt rate against the swept parameter, one line per mission, with intervals."""
    sweep = doc["sweep"]
    fig = _figure(6.0, 4.0)
    ax = fig.add_subplot(1, 1, 1)
    for m in sweep["missions"]:
        xs = [p["value"] for p in m["points"]]
        vals = [_err(p["first_attempt_rate"], p["first_attempt_ci"]) for p in m["points"]]
        ax.errorbar(
            xs,
            [v[0] for v in vals],
            yerr=[[v[1] for v in vals], [v[2] for v in vals]],
            marker="o",
            capsize=3,
            label=m["name"],
        )
    ax.set_xlabel(sweep["name"])
    ax.set_ylabel("first-attempt T-branch success [%]")
    ax.set_ylim(0, 105)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"sweep, {doc['campaign']['trials']} trials per point")
    fig.tight_layout()
    return save_figure_atomic(fig, path, bbox_inches="tight")


def plot_document(doc: Mapping[str, Any], path: str | Path) -> Path:
    """The plot a campaign asks for: the sweep when there is one, else the per-mission bars."""
    return plot_sweep(doc, path) if "sweep" in doc else plot_campaign(doc, path)
