"""Building the inspection report of a run directory (or a campaign directory) as HTML, Markdown or PDF.

The report is a pure function of the directory: everything comes from its
files, images are embedded (base64 PNG), and the only thing that changes
between two builds of the same directory is the generation time, printed in
one place (``generated_utc``). The templates are Jinja2 files shipped in the
package, with autoescape on for HTML (mission names, labels and notes are
text from files, never markup). PDF is the HTML through WeasyPrint (the
``report`` extra); without it ``--format pdf`` is refused in one line.
"""

from __future__ import annotations

import base64
import math
import warnings
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from airo_mission import __version__
from airo_mission.errors import ConfigError
from airo_mission.escaping import markdown
from airo_mission.mission.pipe import PipeNetwork
from airo_mission.report.inputs import JOB_FIELDS, RunData, load_run, read_json
from airo_mission.report.plan import MARKER_COLOURS, plan_png
from airo_mission.telemetry.observations import OBSERVATIONS_CSV, OBSERVATIONS_JSON
from airo_mission.telemetry.segments import Boundary, driven_distance_m, segment_boundaries

__all__ = ["FORMATS", "build_report", "render", "run_context", "campaign_context", "is_campaign_dir", "to_pdf",
           "sim_mark", "SIM_MARKS"]

FORMATS = ("html", "md", "pdf")
CAMPAIGN_FILE = "campaign.json"
_JOB_TITLES = {"site": "Site", "pipe_id": "Pipe", "client": "Client", "operator": "Operator", "notes": "Notes"}


class _MdTrusted(str):
    """Text the report itself made (a base64 image, an already escaped cell): passed as it is."""


def _b64(png: bytes) -> str:
    """An embedded image's data: the report's own text, which the Markdown rule leaves as it is."""
    return _MdTrusted(base64.b64encode(png).decode("ascii"))


def _num(v: Any, fmt: str, unit: str = "", missing: str = "not recorded") -> str:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        return missing
    return f"{v:{fmt}}{unit}"


def _travel(odo: list[float], jumps_at: list[Boundary] | None = None) -> tuple[float, float]:
    """(total distance driven, farthest chainage reached) from the odometry column.

    ``jumps_at``: the boundaries of the segments after the first: what was driven
    across each counts, a resume's jump (the simulated robot put back) does not
    (telemetry/segments.py).
    """
    good = [v for v in odo if math.isfinite(v)]
    if not good:
        return math.nan, math.nan
    return driven_distance_m(good, jumps_at or ()), max(good)


def _css_colour(name: str) -> str:
    """A matplotlib colour name as CSS hex (the plan view's markers and the table's dots match)."""
    from matplotlib.colors import to_hex

    return str(to_hex(name))


#: The mark on every page of a report whose run did not drive the real robot, by the backend it recorded
#: (a run on the CAN backend has none; docs/report.md, "Simulated and emulated runs").
SIM_MARKS = {
    "sim": "SIMULATED: a dry-run on the simulator, not an inspection of a real pipe",
    "can-emulated": "EMULATED: the CAN backend against the robot emulator, not an inspection of a real pipe",
    "replay": "REPLAYED: recorded frames played back, not a live run",
}
CAMPAIGN_MARK = "SIMULATED: Monte Carlo dry-runs on the simulator, not inspections of a real pipe"


def sim_mark(backend: Any) -> str:
    """The page mark for a run recorded with ``backend`` ('' for the CAN backend or a plugin's)."""
    if not isinstance(backend, str) or not backend:
        return "BACKEND NOT RECORDED: this report does not show that the real robot was driven"
    return SIM_MARKS.get(backend, "")


def _pipe_rows(pipe: PipeNetwork | None) -> list[tuple[str, str]]:
    """The pipe file's description of the pipe: size, material, and where chainage 0 is."""
    if pipe is None:
        return []
    size = ", ".join(x for x in (
        f"{pipe.nominal_size} nominal" if pipe.nominal_size else "",
        f"{1000 * pipe.inner_diameter_m:.0f} mm inner diameter",
        pipe.material or "material not given",
    ) if x)
    datum = pipe.chainage_datum
    where = ("the launch point (no datum in the pipe file)" if datum is None else
             f"the launch point, {datum.offset_m:.2f} m from {datum.reference} (column 'from datum')")
    return [("Pipe size and material", size), ("Chainage 0", where)]


def _observation_rows(run: RunData) -> list[dict[str, Any]]:
    offset = run.pipe.chainage_datum.offset_m if run.pipe is not None and run.pipe.chainage_datum else None
    return [
        {"n": i, "t": _num(r.t_s, ".2f", missing="—"), "d": _num(r.distance_m, ".2f", missing="—"),
         "kind": r.kind, "label": r.label, "step": "" if r.step is None else r.step,
         "attempt": "" if r.attempt is None else r.attempt, "cause": r.cause, "detail": r.detail,
         "map": _num(r.map_distance_m, ".2f", missing=""), "code": r.code, "note": r.note,
         "datum": "" if offset is None else _num(r.distance_m + offset, ".2f", missing="—"),
         "colour": _css_colour(MARKER_COLOURS.get(r.kind, "gray"))}
        for i, r in enumerate(run.observations, 1)
    ]


def _robot_text(run: RunData, summary: dict[str, Any]) -> str:
    """The header's robot row: the parameters the run recorded, else the mission file's robot.

    Apart from :func:`run_context` to keep its complexity under the project's bound (issue 24).
    """
    robot = summary.get("robot")
    if isinstance(robot, dict):
        robot = ", ".join(f"{k} {v}" for k, v in robot.items())
    robot = robot or (f"{run.mission.robot} (mission file)" if run.mission is not None else "not recorded")
    return str(robot)


def _run_header(run: RunData, summary: dict[str, Any]) -> list[tuple[str, str]]:
    """The report's header rows (job, times, robot, backend, pipe), each with its 'not recorded' wording.

    Apart from :func:`run_context`: every row has its own fallback, a branch each (issue 24's bound).
    """
    s = summary
    job = [(title, run.job.get(key) or "not given") for key, title in _JOB_TITLES.items() if key in JOB_FIELDS]
    return [
        ("Mission", run.mission_name),
        ("Description", run.mission.description if run.mission is not None and run.mission.description else "—"),
        *job,
        ("Started (UTC)", str(s.get("started_utc") or "unknown (not recorded in this run)")),
        ("Ended (UTC)", str(s.get("ended_utc") or "unknown (not recorded in this run)")),
        ("Robot", _robot_text(run, s)),
        ("Backend", str(s.get("backend") or "not recorded") + (f", seed {s['seed']}" if s.get("seed") is not None else "")),
        ("Software", str(s.get("software_version") or "not recorded in this run")),
        ("Mission SHA-256", str(s.get("mission_sha256") or "not recorded")),
        ("Pipe network", run.pipe.name + f" ({run.pipe_source})" if run.pipe is not None else run.pipe_source),
        *_pipe_rows(run.pipe),
    ]


def _run_summary(
    run: RunData, summary: dict[str, Any], odometry_m: list[float], driven_m: float, farthest_m: float,
    tees: list[dict[str, Any]],
) -> list[tuple[str, str]]:
    """The report's summary rows (result, duration, distances, attempts at tees).

    Apart from :func:`run_context` to keep its complexity under the project's bound (issue 24).
    """
    s = summary
    return [
        ("Result", f"{s.get('result', 'unknown')}" + (f" ({s['reason']})" if s.get("reason") else "")),
        ("Duration", _num(s.get("sim_time_s"), ".1f", " s")),
        ("Distance driven", _num(driven_m, ".2f", " m")),
        ("Farthest chainage", _num(farthest_m, ".2f", " m")),
        ("Final position", _num(odometry_m[-1] if odometry_m else s.get("distance_m"), ".2f", " m")),
        ("Attempts at tees", ", ".join(f"step {st.get('index')}: {st.get('attempts')}" for st in tees) or "no tees"),
        ("Observations", str(len(run.observations))),
    ]


def _run_images(run: RunData, odometry_m: list[float]) -> tuple[list[tuple[str, str]], list[str]]:
    """The embedded images (plan view, telemetry plots) and the note saying why the plots are missing.

    Apart from :func:`run_context` to keep its complexity under the project's bound (issue 24).
    """
    from airo_mission.telemetry.plot import plot_png

    notes: list[str] = []
    with warnings.catch_warnings():
        # matplotlib names a glyph its font lacks by the character itself: a control character in a
        # label would reach the terminal in that warning (escaping.py's terminal rule); the image is unchanged
        warnings.filterwarnings("ignore", message="Glyph .* missing from font", category=UserWarning)
        images: list[tuple[str, str]] = [("Route: plan view", _b64(plan_png(run.pipe, odometry_m, run.observations)))]
        if run.telemetry.get("t_s"):
            images.append(("Telemetry against distance along the pipe", _b64(plot_png(run.run_dir, "distance"))))
            images.append(("Telemetry against time", _b64(plot_png(run.run_dir, "time"))))
        else:
            notes.append("telemetry.csv is missing or empty: no plots")
    return images, notes


def run_context(run: RunData) -> dict[str, Any]:
    """Everything the run templates show, as plain values (no Markup)."""
    s = run.summary
    odo = [float(v) for v in run.telemetry.get("odometry_m", [])]
    driven, farthest = _travel(odo, segment_boundaries(run.events, list(run.telemetry.get("t_s", [])),
                                                       run.telemetry.get("segment")))  # the rows' own segments
    header = _run_header(run, s)
    steps = [st for st in s.get("steps") or [] if isinstance(st, dict)]
    tees = [st for st in steps if st.get("kind") == "tbranch"]
    summary = _run_summary(run, s, odo, driven, farthest, tees)
    rows = _observation_rows(run)
    images, notes = _run_images(run, odo)
    faults = [row for row in rows if row["kind"] in ("fault", "failed attempt", "step failed")]
    return {
        "kind": "run", "title": f"Inspection report: {run.mission_name}", "header": header, "summary": summary,
        "steps": steps, "rows": rows, "images": images, "faults": faults, "notes": notes,
        "result": s.get("result", "unknown"), "version": __version__, "mark": sim_mark(s.get("backend")),
        "datum": run.pipe is not None and run.pipe.chainage_datum is not None,
    }


def is_campaign_dir(path: Path) -> bool:
    return (Path(path) / CAMPAIGN_FILE).is_file()


def _rate(v: Any, ci: Any) -> str:
    if not isinstance(v, int | float) or isinstance(v, bool):
        return "—"
    text = f"{100 * v:.1f} %"
    if isinstance(ci, list | tuple) and len(ci) == 2 and all(isinstance(c, int | float) for c in ci):
        text += f" [{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]"
    return text


def _histogram_key(kv: tuple[str, Any]) -> int:
    return int(kv[0]) if kv[0].isdigit() else 0


def _dict(v: Any) -> dict[str, Any]:
    return v if isinstance(v, dict) else {}


def _counts(counts: Any) -> list[tuple[str, Any]]:
    """Non-zero counts by cause, as the tables list them."""
    return [(k.replace("_", " "), v) for k, v in _dict(counts).items() if isinstance(v, int) and v]


def _junction(row: dict[str, Any]) -> dict[str, Any]:
    """One T-branch step of a campaign: which tee, its rates, and the cause of every failed attempt."""
    from airo_mission.campaign.report import junction_label

    return {
        "label": junction_label(row) if "step_index" in row else "?",
        "first": _rate(row.get("first_attempt_rate"), row.get("first_attempt_ci")),
        "attempts": _num(row.get("mean_attempts"), ".2f", missing="—"),
        "failed": row.get("failed_attempts", "—"),
        "causes": _counts(row.get("attempt_causes")),
        "failed_first": row.get("failed_first_attempts", "—"),
        "first_causes": _counts(row.get("first_attempt_causes")),
    }


def _campaign_mission(m: dict[str, Any]) -> dict[str, Any]:
    latency = _dict(m.get("latency_s"))
    straight = _dict(m.get("passed_straight"))
    causes = [("false triggers", m.get("false_triggers")), ("undetected junctions", m.get("undetected_junctions")),
              ("traverses failed (late trigger or traction loss)", m.get("traverse_failures"))]
    hist: list[tuple[str, Any]] = sorted(((str(k), v) for k, v in _dict(m.get("attempts_histogram")).items()),
                                         key=_histogram_key)
    return {
        "name": str(m.get("name") or m.get("mission") or "?"),
        "first": _rate(m.get("first_attempt_rate"), m.get("first_attempt_ci")),
        "straight": _rate(straight.get("rate"), straight.get("ci")) if straight.get("n") else "no tee passed straight",
        "per_attempt": _rate(m.get("per_attempt_rate"), m.get("per_attempt_ci")),
        "mission": _rate(m.get("mission_success_rate"), m.get("mission_success_ci")),
        "attempts": _num(m.get("mean_attempts"), ".2f", missing="—"),
        "latency": _num(latency.get("median"), ".3f", " s", missing="—")
        + " / " + _num(latency.get("p95"), ".3f", " s", missing="—"),
        "causes": [(k, v) for k, v in causes if isinstance(v, int)],
        "failures": _counts(m.get("failures")),
        "results": sorted((str(k), v) for k, v in _dict(m.get("results")).items()),
        "histogram": hist,
        "junctions": [_junction(r) for r in m.get("tbranch_steps") or [] if isinstance(r, dict)],
    }


def campaign_context(path: Path) -> dict[str, Any]:
    """The campaign templates' values from ``campaign.json`` (and ``campaign.png`` if present)."""
    doc = read_json(Path(path) / CAMPAIGN_FILE)
    if not isinstance(doc, dict) or not isinstance(doc.get("missions"), list):
        raise ConfigError(f"{Path(path) / CAMPAIGN_FILE}: not a campaign document")
    info = _dict(doc.get("campaign"))
    missions = [_campaign_mission(m) for m in doc["missions"] if isinstance(m, dict)]
    images = []
    png = Path(path) / "campaign.png"
    if png.is_file():
        images.append(("Success rates", _b64(png.read_bytes())))
    header = [(k.replace("_", " "), f"{v:.4g}" if isinstance(v, float) else str(v)) for k, v in info.items()]
    return {"kind": "campaign", "title": f"Campaign report: {Path(path).name}", "header": header,
            "missions": missions, "images": images, "version": __version__, "mark": CAMPAIGN_MARK}


def _md_cell(value: Any) -> _MdTrusted:
    """A Markdown table cell: inline text (escaping.markdown), no pipe or newline to break the table."""
    return value if isinstance(value, _MdTrusted) else _MdTrusted(markdown(value))


def _md_finalize(value: Any) -> Any:
    """Every ``{{ }}`` of a Markdown template: text through the Markdown rule, numbers as they are."""
    if isinstance(value, _MdTrusted) or isinstance(value, int | float):
        return value
    return _md_cell(value)


def _environment(fmt: str) -> Any:
    """Jinja2 for one format: HTML with autoescape on, Markdown with every value through its rule."""
    from jinja2 import Environment, PackageLoader, StrictUndefined

    env = Environment(
        loader=PackageLoader("airo_mission.report", "templates"),
        autoescape=fmt == "html",
        finalize=_md_finalize if fmt == "md" else None,
        undefined=StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.filters["md"] = _md_cell
    return env


def render(context: dict[str, Any], fmt: str, generated_utc: str) -> str:
    """The report text in ``fmt`` (html or md) from a context."""
    fmt = "md" if fmt == "md" else "html"
    name = f"{context['kind']}.{fmt}.j2"
    return str(_environment(fmt).get_template(name).render(**context, generated_utc=generated_utc))


def to_pdf(html: str) -> bytes:
    """HTML → PDF through WeasyPrint (the ``report`` extra)."""
    try:
        from weasyprint import HTML
    except ImportError:
        raise ConfigError("--format pdf needs WeasyPrint: pip install 'airo-mission[report]'") from None
    except OSError as exc:  # WeasyPrint is there but pango is not
        raise ConfigError(f"--format pdf: WeasyPrint cannot load its libraries ({str(exc)[:120]}); "
                          "install pango (docs/report.md)") from None
    return bytes(HTML(string=html).write_pdf())


def build_report(
    path: Path, fmt: str = "html", pipe: PipeNetwork | None = None,
    now: Callable[[], datetime] = lambda: datetime.now(UTC),
) -> bytes:
    """The report of a run or campaign directory in ``fmt``; writes the observations files if missing."""
    if fmt not in FORMATS:
        raise ConfigError(f"--format {fmt}: not one of {', '.join(FORMATS)}")
    path = Path(path)
    if is_campaign_dir(path):
        context = campaign_context(path)
    else:
        run = load_run(path, pipe=pipe)
        if not (path / OBSERVATIONS_CSV).exists() or not (path / OBSERVATIONS_JSON).exists():
            _write_observations_quietly(run)
        context = run_context(run)
    generated = now().strftime("%Y-%m-%dT%H:%M:%SZ")
    text = render(context, "md" if fmt == "md" else "html", generated)
    return to_pdf(text) if fmt == "pdf" else text.encode("utf-8")


def _write_observations_quietly(run: RunData) -> None:
    """The table beside the run, for spreadsheets; a read-only run directory only loses the files."""
    from airo_mission.telemetry.observations import save_observations

    try:
        save_observations(run.run_dir, run.mission_name, run.observations)
    except ConfigError:
        pass
