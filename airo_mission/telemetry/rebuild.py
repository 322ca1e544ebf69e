"""Rebuild ``summary.json`` from what a run directory still holds after a crash.

The runner writes ``summary.json`` only at the end of a run. A run killed
with SIGKILL (or a host that lost power) leaves ``telemetry.csv`` (flushed
every 20 rows, i.e. at most 1 s at risk) and ``events.jsonl`` (flushed on
every event) behind; this module turns them back into the same document the
runner would have written: step results from the ``transition`` events,
attempts from ``detector_armed``, detections from ``detection``, the end from
``fault`` / ``interrupted`` / the final transition, times and ticks from the
telemetry rows. A resumed run (a ``resumed`` event, rows and events appended
to the same directory) is rebuilt as one run, the way the runner summarises it. A run that never reached a final state (killed) is reported
as ``interrupted`` with exit code 137 (128 + SIGKILL) and ``rebuilt: true``.

Values that only the live process knew (``wall_time_s``, ``backend``,
``overruns``) are taken from an existing ``summary.json`` when one is there
and readable, else ``None``. A partial last line in either file (a crash
mid-write) is ignored. Reading is capped (:data:`MAX_RUN_FILE_BYTES`) so a
hostile or corrupted run directory cannot exhaust memory.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from airo_mission.errors import ConfigError
from airo_mission.telemetry.recorder import COLUMNS, json_safe
from airo_mission.telemetry.run_dir import EVENTS_FILE, MISSION_FILE, SUMMARY_FILE, TELEMETRY_FILE
from airo_mission.telemetry.summary import build_summary, step_entry

__all__ = ["rebuild_summary", "write_rebuilt_summary", "RunFiles", "read_run_files", "EXIT_KILLED",
           "MAX_RUN_FILE_BYTES"]

EXIT_KILLED = 137
"""Exit code reported for a run that ended without a final state (128 + SIGKILL)."""

MAX_RUN_FILE_BYTES = 512 << 20
"""A 50 ms run of 24 h is ~130 MB of telemetry; anything beyond 512 MiB is not a run file."""

_FINAL = {"completed", "aborted", "faulted", "interrupted"}
_STEP_STATE = re.compile(r"^step(\d+)(?:_|$)")
_EXIT_BY_KIND = {"sigint": 130, "sigterm": 143}
_DETECTION_KEYS = ("t_s", "distance_m", "delta_psi2_deg", "statistic", "detector", "attempt")


@dataclass
class RunFiles:
    """The readable content of one run directory."""

    run_dir: Path
    events: list[dict[str, Any]]
    t_s: list[float]
    odometry_m: list[float]
    step_kinds: list[str]
    mission_name: str
    mission_sha256: str | None
    previous: dict[str, Any] | None = None
    dropped_lines: int = 0
    notes: list[str] = field(default_factory=list)


def _read_capped(path: Path) -> bytes:
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_RUN_FILE_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if len(raw) > MAX_RUN_FILE_BYTES:
        raise ConfigError(f"{path}: larger than {MAX_RUN_FILE_BYTES >> 20} MiB, not a run file")
    return raw


def _complete_lines(raw: bytes) -> tuple[list[str], int]:
    """Lines ended by a newline (a crash can leave a partial last one, which is dropped)."""
    text = raw.decode("utf-8", errors="replace")
    parts = text.split("\n")
    partial = 1 if parts[-1] else 0
    return parts[:-1], partial


def _read_events(path: Path) -> tuple[list[dict[str, Any]], int]:
    if not path.is_file():
        return [], 0
    lines, dropped = _complete_lines(_read_capped(path))
    events: list[dict[str, Any]] = []
    for line in lines:
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            dropped += 1
            continue
        if isinstance(record, dict) and isinstance(record.get("event"), str):
            events.append(record)
        else:
            dropped += 1
    return events, dropped


def _read_telemetry(path: Path) -> tuple[list[float], list[float], int]:
    if not path.is_file():
        raise ConfigError(f"{path.parent}: not a run directory (no {TELEMETRY_FILE})")
    lines, dropped = _complete_lines(_read_capped(path))
    if not lines:
        raise ConfigError(f"{path}: empty telemetry file (no header)")
    reader = csv.reader(io.StringIO("\n".join(lines)))
    header = next(reader, None)
    if header is None or tuple(header[: len(COLUMNS)]) != COLUMNS[: len(header)] or "t_s" not in header:
        raise ConfigError(f"{path}: not a telemetry file (header {header!r})")
    i_t, i_odo = header.index("t_s"), header.index("odometry_m") if "odometry_m" in header else -1
    t_s: list[float] = []
    odo: list[float] = []
    for row in reader:
        try:
            t = float(row[i_t])
            d = float(row[i_odo]) if i_odo >= 0 else float("nan")
        except (ValueError, IndexError):
            dropped += 1
            continue
        if len(row) != len(header):
            dropped += 1
            continue
        t_s.append(t)
        odo.append(d)
    return t_s, odo, dropped


def _mission_facts(path: Path) -> tuple[str, list[str], str | None]:
    """(name, step kinds, sha256) of the run's mission copy, read with the safe YAML loader."""
    if not path.is_file():
        return "", [], None
    from airo_mission.mission.safe_yaml import decode_text, parse_yaml  # the one safe YAML reader

    raw = _read_capped(path)
    digest = hashlib.sha256(raw).hexdigest()
    try:
        data = parse_yaml(decode_text(raw, str(path)), str(path)).data
    except Exception:  # noqa: BLE001 - a damaged copy only loses the names, not the rebuild
        return "", [], digest
    name = data.get("name") if isinstance(data.get("name"), str) else ""
    kinds: list[str] = []
    steps = data.get("steps")
    if isinstance(steps, list):
        for step in steps:
            if isinstance(step, dict) and len(step) == 1:
                kinds.append(str(next(iter(step))))
            else:
                kinds.append("?")
    return name, kinds, digest


def read_run_files(run_dir: Path) -> RunFiles:
    """Everything readable in ``run_dir``; ConfigError when it is not a run directory."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir}: not a directory")
    t_s, odo, dropped_rows = _read_telemetry(run_dir / TELEMETRY_FILE)
    events, dropped_events = _read_events(run_dir / EVENTS_FILE)
    name, kinds, digest = _mission_facts(run_dir / MISSION_FILE)
    previous = None
    summary_path = run_dir / SUMMARY_FILE
    if summary_path.is_file():
        try:
            doc = json.loads(_read_capped(summary_path))
            previous = doc if isinstance(doc, dict) else None
        except (json.JSONDecodeError, UnicodeDecodeError):
            previous = None
    if not name:
        started = next((e for e in events if e["event"] == "run_started"), None)
        name = str(started.get("mission", "")) if started else ""
    files = RunFiles(run_dir, events, t_s, odo, kinds, name or run_dir.name, digest, previous,
                     dropped_rows + dropped_events)
    return files


@dataclass
class _Step:
    result: str = "not_reached"
    reason: str = ""
    started_s: float | None = None
    ended_s: float | None = None
    attempts: int = 0
    detections: list[dict[str, Any]] = field(default_factory=list)
    exhausted: str = ""


def _step_of(state: Any) -> int | None:
    m = _STEP_STATE.match(state) if isinstance(state, str) else None
    return int(m.group(1)) if m else None


def rebuild_summary(run_dir: Path) -> dict[str, Any]:
    """The summary document of the run in ``run_dir``, rebuilt from its telemetry and events."""
    files = read_run_files(run_dir)
    events = files.events
    n_steps = len(files.step_kinds)
    for e in events:  # a mission copy may be missing: size the steps from the events
        for key in ("from", "to", "state"):
            idx = _step_of(e.get(key))
            if idx is not None:
                n_steps = max(n_steps, idx + 1)
        if isinstance(e.get("step"), int):
            n_steps = max(n_steps, e["step"] + 1)
    kinds = files.step_kinds + ["?"] * (n_steps - len(files.step_kinds))
    steps = [_Step() for _ in range(n_steps)]
    result: str | None = None
    reason = ""
    exit_code: int | None = None
    final_state = "idle"
    last_t = files.t_s[-1] if files.t_s else 0.0
    last_distance = files.odometry_m[-1] if files.odometry_m else 0.0
    seed: Any = None
    reason_step: int | None = None
    for e in events:
        name = e["event"]
        t = e.get("t_s")
        t = float(t) if isinstance(t, int | float) else None
        if t is not None:
            last_t = max(last_t, t)
        if isinstance(e.get("distance_m"), int | float):
            last_distance = float(e["distance_m"])
        step_i = e.get("step") if isinstance(e.get("step"), int) and 0 <= e["step"] < n_steps else None
        if name == "run_started":
            seed = e.get("seed") if seed is None else seed
        elif name == "resumed":
            # A resumed run continues in the same directory: the earlier ending no longer holds, and
            # the steps it cut short are entered again (docs/engine.md, "Checkpoint and resume").
            result, reason, exit_code, reason_step = None, "", None, None
            for st in steps:
                if st.result in ("interrupted", "faulted", "running"):
                    st.result, st.reason, st.ended_s = "not_reached", "", None
                    st.started_s, st.attempts, st.detections, st.exhausted = None, 0, [], ""
        elif name == "detector_armed" and step_i is not None:
            steps[step_i].attempts = max(steps[step_i].attempts, int(e.get("attempt") or 1))
        elif name == "detection" and step_i is not None:
            steps[step_i].detections.append({k: e[k] for k in _DETECTION_KEYS if k in e})
        elif name == "retries_exhausted" and step_i is not None:
            # Recorded right after the step's closing transition: it refines that step's reason.
            st = steps[step_i]
            st.exhausted = str(e.get("reason", ""))
            if st.result == "aborted":
                st.reason = st.exhausted
                if reason_step == step_i:
                    reason = f"step {step_i} ({kinds[step_i]}): {st.reason}"
        elif name == "transition":
            src, dst = e.get("from"), str(e.get("to", ""))
            final_state = dst
            i_src, i_dst = _step_of(src), _step_of(dst)
            if i_dst is not None and i_dst != i_src:
                st = steps[i_dst]
                st.started_s, st.result = t, "running"
                st.attempts = max(st.attempts, 1)
            trigger = str(e.get("trigger", ""))
            if i_src is not None and i_dst != i_src and trigger not in ("sigint", "sigterm") and dst not in (
                "faulted", "interrupted"
            ):
                st = steps[i_src]
                st.ended_s = t
                if dst.startswith("step") or dst == "completed":
                    st.result, st.reason = "completed", str(e.get("reason", ""))
                else:
                    st.result = "aborted"
                    st.reason = st.exhausted or f"{trigger}: {e.get('reason', '')}"
                    if not reason:
                        reason = f"step {i_src} ({kinds[i_src]}): {st.reason}"
                        reason_step = i_src
            if dst == "completed":
                result, reason = "completed", f"all {n_steps} steps completed"
            elif dst == "aborted":
                result, reason = "aborted", reason or "aborted"
        elif name in ("fault", "interrupted"):
            kind = str(e.get("kind", ""))
            result = "faulted" if name == "fault" else "interrupted"
            reason = f"{kind}: {e.get('reason', '')}"
            exit_code = 3 if name == "fault" else _EXIT_BY_KIND.get(kind, 130)
            i_state = _step_of(e.get("state"))
            if i_state is not None and i_state < n_steps:
                st = steps[i_state]
                st.result, st.reason, st.ended_s = result, reason, t
            final_state = result
    rebuilt_from_crash = result is None
    if result is None:
        result = "interrupted"
        reason = (
            f"run ended without a final state (process killed?); rebuilt from {len(files.t_s)} "
            f"telemetry rows and {len(events)} events"
        )
        exit_code = EXIT_KILLED
        for st in steps:
            if st.result == "running":
                st.result, st.reason, st.ended_s = "interrupted", "run ended here", last_t
    if exit_code is None:
        exit_code = {"completed": 0, "aborted": 1}[result]
    first_t = files.t_s[0] if files.t_s else last_t
    entries = []
    for i, st in enumerate(steps):
        ended = st.ended_s if st.ended_s is not None else (last_t if st.started_s is not None else None)
        entries.append(step_entry(i, kinds[i], st.result, st.reason, st.attempts, st.started_s, ended,
                                  st.detections))
    prev = files.previous or {}
    doc = build_summary(
        mission=files.mission_name,
        result=result,
        reason=reason,
        exit_code=exit_code,
        steps=entries,
        sim_time_s=last_t - first_t,
        wall_time_s=0.0,
        seed=prev.get("seed", seed),
        extra={
            "backend": prev.get("backend"),
            "final_state": final_state,
            "ticks": len(files.t_s),
            "overruns": prev.get("overruns"),
            "distance_m": last_distance,
            "mission_sha256": prev.get("mission_sha256", files.mission_sha256),
            **({"resumes": prev["resumes"]} if "resumes" in prev else {}),
            "rebuilt": True,
            "rebuilt_after_crash": rebuilt_from_crash,
            "dropped_lines": files.dropped_lines,
        },
    )
    doc["wall_time_s"] = prev.get("wall_time_s")
    return json_safe(doc)  # type: ignore[no-any-return]


def write_rebuilt_summary(run_dir: Path) -> dict[str, Any]:
    """Rebuild and write ``summary.json`` atomically (temporary file + rename); returns it."""
    doc = rebuild_summary(run_dir)
    path = Path(run_dir) / SUMMARY_FILE
    tmp = path.with_suffix(".json.tmp")
    try:
        tmp.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
        tmp.replace(path)
    except OSError as exc:
        raise ConfigError(f"cannot write {path}: {exc.strerror or exc}") from None
    return doc
