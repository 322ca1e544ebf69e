"""Loading mission and pipe files: safe YAML, schema, robot checks, feasibility.

Public API: :func:`load_mission`, :func:`load_mission_text`, :func:`load_pipe`,
:func:`check_file`, :func:`builtin_courses`, :class:`LoadedMission`. Every
problem of a file is collected and raised at once as one
:class:`~airo_mission.errors.MissionFileError` whose items carry file, line,
column and field path; nothing else escapes for bad input.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from airo_mission.errors import ErrorItem, MissionFileError
from airo_mission.mission.advice import mission_warnings
from airo_mission.mission.backend_options import mission_paths
from airo_mission.mission.checks import Registries, check_robot_and_plugins
from airo_mission.mission.feasibility import feasibility_report
from airo_mission.mission.model import Mission
from airo_mission.mission.parts import MissionParts, WrittenPipe
from airo_mission.mission.pipe import PipeNetwork
from airo_mission.mission.positions import pydantic_errors
from airo_mission.mission.references import (
    _inside_mission_folder,
    is_robot_file_ref,
    mission_robot_file,
    with_robot_noise,
)
from airo_mission.mission.safe_yaml import ParsedYaml, decode_text, parse_yaml, read_text
from airo_mission.names import suggest
from airo_mission.robot.params import PROFILES, RobotParams

__all__ = [
    "LoadedMission",
    "load_mission",
    "load_mission_text",
    "load_pipe",
    "check_file",
    "check_file_report",
    "builtin_courses",
    "is_pipe_data",
]


@dataclass(frozen=True)
class LoadedMission:
    """A validated mission with everything it refers to resolved."""

    path: str
    text: str
    sha256: str
    mission: Mission
    pipe: PipeNetwork | None
    robot: RobotParams
    warnings: tuple[ErrorItem, ...] = ()
    """Settings that validate but cannot work as meant (``validate`` prints them; see mission/advice.py)."""
    robot_noise: tuple[tuple[str, float], ...] = ()
    """Noise fields of the mission's robot file (``robot: ROBOT.yaml``), for simulators built for it."""


def _courses_root() -> Any:
    return resources.files("airo_mission.mission") / "courses"


_COURSES: list[str] | None = None


def builtin_courses() -> list[str]:
    """Names of the built-in pipe networks (``courses/A`` ... ``courses/J``)."""
    global _COURSES  # a read-only cache of packaged file names
    if _COURSES is None:
        root = _courses_root()
        _COURSES = sorted(
            f"courses/{p.name[:-5]}" for p in root.iterdir() if p.name.endswith(".yaml")
        )
    return list(_COURSES)


def _sort(items: list[ErrorItem]) -> list[ErrorItem]:
    return sorted(items, key=lambda e: (e.line, e.column))


# ---------------------------------------------------------------- pipes


def _raw_bore_m(data: Any) -> float | None:
    """The pipe's inner diameter as written, if it is a number the schema accepts."""
    return WrittenPipe.from_data(data).bore_m


def _geometry_errors(parsed: ParsedYaml) -> list[ErrorItem]:
    """Geometry no pipe can have, judged on the numbers as written (so it shows beside schema errors).

    A bend whose centre-line radius is less than half the bore would fold the
    pipe's inner wall through its own axis.
    """
    written = WrittenPipe.from_data(parsed.data)
    bore = written.bore_m
    out: list[ErrorItem] = []
    for i, radius in written.bend_radii_m:
        if bore is not None and radius < bore / 2:
            path = ("segments", i, "bend", "radius_m")
            line, col = parsed.positions.of_value(path)
            out.append(ErrorItem(parsed.file, line, col, ".".join(map(str, path)),
                                 f"a bend's centre-line radius {radius:g} m is less than half the bore "
                                 f"(inner_diameter_m {bore:g} m / 2 = {bore / 2:g} m): no pipe bends that tightly"))
    return out


def _pipe_warnings(parsed: ParsedYaml) -> list[ErrorItem]:
    """A pipe file alone: a bore no built-in robot profile fits (a mission's overrides may still)."""
    bore = _raw_bore_m(parsed.data)
    if bore is None or any(r.pipe_diameter_min_m - 1e-9 <= bore <= r.pipe_diameter_max_m + 1e-9
                           for r in PROFILES.values()):
        return []
    ranges = ", ".join(f"{name} {r.pipe_diameter_min_m * 1000:.1f}-{r.pipe_diameter_max_m * 1000:.1f} mm"
                       for name, r in PROFILES.items())
    line, col = parsed.positions.of_value(("inner_diameter_m",))
    return [ErrorItem(parsed.file, line, col, "inner_diameter_m",
                      f"inner diameter {bore * 1000:.0f} mm fits no robot profile ({ranges}): a mission "
                      "cannot run in this pipe without robot_overrides")]


def _pipe_from_parsed(parsed: ParsedYaml) -> tuple[PipeNetwork | None, list[ErrorItem]]:
    errors = list(parsed.errors) + _geometry_errors(parsed)
    try:
        pipe = PipeNetwork.model_validate(parsed.data)
    except ValidationError as exc:
        errors += pydantic_errors(exc, parsed.data, parsed.positions, parsed.file,
                                  root=PipeNetwork, hints=parsed.hints, skip=parsed.flagged)
        return None, _sort(errors)
    return (pipe if not errors else None), _sort(errors)


def _as_built_errors(mission: Mission | None, pipe: PipeNetwork, parsed: ParsedYaml) -> list[ErrorItem]:
    """The simulator's as-built error must fit the pipe (issue 28 item 4; h6's check, a minimal call here)."""
    from airo_mission.backends.sim.as_built import as_built_problem

    error = getattr(mission.backend.options, "as_built", None) if mission is not None else None
    problem = as_built_problem(pipe, error) if error is not None else None
    if problem is None:
        return []
    line, col = parsed.positions.of_value(("backend", "sim", "as_built"))
    return [ErrorItem(parsed.file, line, col, "backend.sim.as_built", problem)]


def _pipe_source(ref: str, base_dir: Path | None) -> tuple[str, str]:
    """(file name shown in errors, text) of a pipe reference; MissionFileError if unreadable."""
    if ref.startswith("courses/"):
        if ref not in builtin_courses():
            known = builtin_courses()
            raise MissionFileError(ref, [ErrorItem(
                ref, 0, 0, "", f"unknown built-in course '{ref}'{suggest(ref, known)}; "
                f"known: {', '.join(known)}")])
        raw = (_courses_root() / f"{ref[len('courses/'):]}.yaml").read_bytes()
        return ref, decode_text(raw, ref)
    path = Path(ref) if base_dir is None or Path(ref).is_absolute() else base_dir / ref
    file = os.path.normpath(str(path))
    text, _ = read_text(path, file)
    return file, text


def _outside_mission_folder(ref: str, base_dir: Path | None) -> str | None:
    """Why a mission's ``pipe:`` path may not be read, or None when it is inside the mission's folder."""
    return _inside_mission_folder(ref, base_dir, "pipe file")[1]


def _backend_files(
    parts: MissionParts, base_dir: Path | None, parsed: ParsedYaml
) -> tuple[dict[str, str], list[ErrorItem]]:
    """Every backend option that names a file (``x-mission-file``), resolved inside the mission's folder.

    As ``pipe:`` is: the replay backend's ``log_path`` today, any backend's
    marked field tomorrow (mission/backend_options.py, ``mission_paths``).
    """
    backend = parts.backend
    if backend is None:
        return {}, []
    resolved: dict[str, str] = {}
    errors: list[ErrorItem] = []
    for field_name, value, what in mission_paths(parts.backend_options):
        target, why = _inside_mission_folder(value, base_dir, what)
        if why is None and target is not None:
            resolved[field_name] = str(target)
            continue
        path = ("backend", backend.name, field_name)
        line, col = parsed.positions.of_value(path)
        errors.append(ErrorItem(parsed.file, line, col, ".".join(path), why or f"{what} cannot be resolved"))
    return resolved, errors


def load_pipe(ref: str, base_dir: Path | None = None) -> PipeNetwork:
    """A pipe network by built-in name (``courses/D``) or path (relative to ``base_dir``).

    Errors point into the pipe file (its own file name, line and column).
    """
    file, text = _pipe_source(ref, base_dir)
    pipe, errors = _pipe_from_parsed(parse_yaml(text, file, what="pipe file"))
    if pipe is None:
        raise MissionFileError(file, errors)
    return pipe


def _mission_pipe(
    ref: str, base_dir: Path | None, parsed: ParsedYaml
) -> tuple[PipeNetwork | None, list[ErrorItem], list[ErrorItem], float | None]:
    """(pipe, errors at the mission's ``pipe`` key, errors inside the pipe file, bore as written).

    The bore is given even when the pipe file has errors, so that the robot's
    range is checked in the same run.
    """
    line, col = parsed.positions.of_value(("pipe",))

    def here(message: str) -> ErrorItem:
        return ErrorItem(parsed.file, line, col, "pipe", message)

    if not ref.startswith("courses/"):
        outside = _outside_mission_folder(ref, base_dir)
        if outside is not None:
            return None, [here(outside)], [], None
    try:
        file, text = _pipe_source(ref, base_dir)
    except MissionFileError as exc:
        first = exc.errors[0]
        if first.line == 0:
            what = "pipe file" if not ref.startswith("courses/") else "pipe network"
            return None, [here(f"{what} '{ref}': {first.message}")], [], None
        return None, [here(f"pipe file '{ref}' cannot be read")], exc.errors, None
    try:
        parsed_pipe = parse_yaml(text, file, what="pipe file")
    except MissionFileError as exc:
        return None, [here(f"pipe file '{ref}' is invalid (see {file})")], exc.errors, None
    pipe, errors = _pipe_from_parsed(parsed_pipe)
    if pipe is None:
        n = len(errors)
        return None, [here(f"pipe file '{ref}' has {n} error{'s' if n != 1 else ''} "
                           f"(see {file})")], errors, _raw_bore_m(parsed_pipe.data)
    return pipe, [], [], pipe.inner_diameter_m


# ---------------------------------------------------------------- missions


@dataclass(frozen=True)
class _Checked:
    mission: Mission | None
    pipe: PipeNetwork | None
    robot: RobotParams | None
    errors: list[ErrorItem]
    warnings: list[ErrorItem]
    robot_noise: dict[str, float] = dataclasses.field(default_factory=dict)


def _check_mission(parsed: ParsedYaml, base_dir: Path | None, registries: Registries | None) -> _Checked:
    data: dict[str, Any] = parsed.data
    errors = list(parsed.errors)
    mission: Mission | None
    try:
        mission = Mission.model_validate(data)
        parts = MissionParts.from_mission(mission)
    except ValidationError as exc:
        mission = None
        errors += pydantic_errors(exc, data, parsed.positions, parsed.file, root=Mission,
                                  hints=parsed.hints, skip=parsed.flagged)
        parts = MissionParts.from_data(data)
    robot_file_errors: list[ErrorItem] = []
    noise: dict[str, float] = {}
    if is_robot_file_ref(parts.robot):
        settings, here_errors, robot_file_errors = mission_robot_file(str(parts.robot), base_dir, parsed)
        errors += here_errors
        parts.robot_file = True
        if settings is not None:
            parts.base_robot = settings.robot
            noise = dict(settings.noise)
    robot, robot_errors = check_robot_and_plugins(
        parts, parsed.positions, parsed.file, registries, hints=parsed.hints, skip=parsed.flagged
    )
    errors += robot_errors
    warnings = mission_warnings(parts.steps, parts.control, parsed.positions, parsed.file, mapped=parts.mapped)
    files, file_errors = _backend_files(parts, base_dir, parsed)
    errors += file_errors
    if mission is not None and parts.backend_options is not None:
        options = parts.backend_options
        if files:  # the backend opens exactly the file checked here, wherever the command runs from
            options = options.model_copy(update=files)
        mission = mission.model_copy(update={"backend": mission.backend.with_options(options)})
        if noise:
            mission = with_robot_noise(mission, noise)
    pipe: PipeNetwork | None = None
    pipe_errors: list[ErrorItem] = []
    if parts.pipe is not None:
        pipe, here, pipe_errors, bore_m = _mission_pipe(parts.pipe, base_dir, parsed)
        errors += here
        if bore_m is not None and robot is not None and not (
            robot.pipe_diameter_min_m - 1e-9 <= bore_m <= robot.pipe_diameter_max_m + 1e-9
        ):
            line, col = parsed.positions.of_value(("pipe",))
            errors.append(ErrorItem(
                parsed.file, line, col, "pipe",
                f"pipe inner diameter {bore_m * 1000:.0f} mm is outside the "
                f"robot's range {robot.pipe_diameter_min_m * 1000:.1f}-"
                f"{robot.pipe_diameter_max_m * 1000:.1f} mm (4-5 in for AIRo-5.2)",
            ))
        if pipe is not None:
            walk_errors, walk_warnings = feasibility_report(parts.steps, pipe, parsed.file, parsed.positions)
            errors += walk_errors
            warnings += walk_warnings
            errors += _as_built_errors(mission, pipe, parsed)
    # Do not report a field twice (e.g. a YAML 1.1 number already explained).
    unique: list[ErrorItem] = []
    seen: set[tuple[int, int, str, str]] = set()
    for e in errors:
        k = (e.line, e.column, e.path, e.message)
        if k not in seen:
            seen.add(k)
            unique.append(e)
    return _Checked(mission, pipe, robot, _sort(unique) + pipe_errors + robot_file_errors, _sort(warnings), noise)


def load_mission_text(
    text: str,
    file: str = "<mission>",
    base_dir: Path | None = None,
    *,
    registries: Registries | None = None,
) -> LoadedMission:
    """Validate and resolve mission ``text`` (``file`` names it in errors)."""
    parsed = parse_yaml(text, file)
    checked = _check_mission(parsed, base_dir, registries)
    mission, robot, errors = checked.mission, checked.robot, checked.errors
    if errors or mission is None or robot is None:
        raise MissionFileError(file, errors or [ErrorItem(file, 1, 1, "", "invalid mission")])
    digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
    return LoadedMission(file, text, digest, mission, checked.pipe, robot, tuple(checked.warnings),
                         tuple(checked.robot_noise.items()))


def load_mission(path: str | Path, *, registries: Registries | None = None) -> LoadedMission:
    """Read, validate and resolve one mission file; MissionFileError lists every problem.

    A relative ``pipe:`` path is resolved against the mission file's directory.
    """
    file = str(path)
    text, raw = read_text(path, file)
    loaded = load_mission_text(text, file, Path(path).parent, registries=registries)
    return LoadedMission(file, text, hashlib.sha256(raw).hexdigest(), loaded.mission,
                         loaded.pipe, loaded.robot, loaded.warnings, loaded.robot_noise)


def is_pipe_data(data: Any) -> bool:
    """A pipe file has ``segments`` and no ``steps``; anything else is read as a mission."""
    return isinstance(data, dict) and "segments" in data and "steps" not in data


def check_file(path: str | Path, *, registries: Registries | None = None) -> list[ErrorItem]:
    """Every error of a mission *or pipe* file (empty when valid); never raises for bad input.

    Used by ``airo-mission validate``: pipe files (``missions/pipes/*.yaml``) are
    recognised by their ``segments`` key and checked as pipe networks.
    """
    return check_file_report(path, registries=registries)[0]


def check_file_report(
    path: str | Path, *, registries: Registries | None = None
) -> tuple[list[ErrorItem], list[ErrorItem]]:
    """(errors, warnings) of a mission or pipe file; never raises for bad input.

    Warnings (mission/advice.py, the search-window check of
    mission/feasibility.py) do not make a file invalid.
    """
    file = str(path)
    try:
        text, _ = read_text(path, file)
        parsed = parse_yaml(text, file)
        if is_pipe_data(parsed.data):
            return _pipe_from_parsed(parsed)[1], _pipe_warnings(parsed)
        checked = _check_mission(parsed, Path(path).parent, registries)
        return checked.errors, checked.warnings
    except MissionFileError as exc:
        return list(exc.errors), []
