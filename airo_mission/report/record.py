"""What ``run``/``dry-run`` add to a run directory for its report: ``pipe.yaml`` and ``job.json``.

The run's ``mission.yaml`` names its pipe network by a path relative to the
mission's folder, which the run directory does not hold; so the resolved
pipe network is written beside it as ``pipe.yaml``, and the report of the
directory needs nothing from outside it. ``--operator NAME`` goes into
``job.json`` (the mission file, and so its hash, stays as it was run). Both
are written atomically after the run. A resume sets non-engine files aside
(``job.part2.json``); the newest set-aside ``job.json`` is carried over when
no new ``--operator`` is given.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import yaml

from airo_mission.errors import ConfigError
from airo_mission.escaping import terminal
from airo_mission.mission.pipe import PipeNetwork
from airo_mission.output_files import write_atomic
from airo_mission.report.inputs import JOB_FILE, PIPE_FILE

__all__ = ["record_job", "pipe_yaml", "check_operator", "MAX_OPERATOR_CHARS"]

MAX_OPERATOR_CHARS = 200


def check_operator(name: str | None) -> str | None:
    """``--operator`` as given, or ConfigError: printable text of at most 200 characters."""
    if name is None:
        return None
    if not name.strip() or len(name) > MAX_OPERATOR_CHARS or not name.isprintable():
        raise ConfigError(
            f"--operator {name[:40]!r}: give a name of 1-{MAX_OPERATOR_CHARS} printable characters"
        )
    return name.strip()


def pipe_yaml(pipe: PipeNetwork) -> str:
    """A pipe network as pipe-file text (loads back to an equal PipeNetwork)."""
    data = pipe.model_dump(mode="json", exclude_none=True)  # unnamed features stay as they were written
    # the name in the comment through the terminal rule: a newline in it would end the comment and add YAML
    head = f"# the pipe network this run went through ({terminal(pipe.name)}), written by airo-mission\n"
    return head + yaml.safe_dump(data, sort_keys=False, allow_unicode=True)


def _carried_job(run_dir: Path) -> str | None:
    parts = sorted(run_dir.glob("job.part*.json"), key=lambda p: (len(p.name), p.name))
    return parts[-1].read_text(encoding="utf-8") if parts else None


def record_job(run_dir: Path, pipe: PipeNetwork | None, operator: str | None, *, durable: bool = True) -> None:
    """Write ``pipe.yaml`` (when the mission has a pipe) and ``job.json`` (operator given or carried over).

    ``durable=False`` (a simulated run): atomic by rename, without an fsync (see ``write_atomic``).

    Never fails the run that was just recorded: an OS error is printed as a warning.
    """
    try:
        _record(Path(run_dir), pipe, operator, durable)
    except (ConfigError, OSError) as exc:
        print(f"airo-mission: warning: {run_dir}: report files not written ({exc})", file=sys.stderr)


def _record(run_dir: Path, pipe: PipeNetwork | None, operator: str | None, durable: bool) -> None:
    if pipe is not None:
        write_atomic(run_dir / PIPE_FILE, pipe_yaml(pipe), durable=durable)
    if operator:
        write_atomic(run_dir / JOB_FILE, json.dumps({"operator": operator}, ensure_ascii=False) + "\n", durable=durable)
    elif not (run_dir / JOB_FILE).exists():
        carried = _carried_job(run_dir)
        if carried is not None:
            write_atomic(run_dir / JOB_FILE, carried, durable=durable)
