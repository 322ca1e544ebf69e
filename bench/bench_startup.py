"""Start-up benchmark: what a command costs as a whole process, against Python's own import floor.

Prints one JSON document. Each figure is a whole ``airo-mission`` process (the
interpreter's start-up, the imports, the command), run ``--runs`` times
(at least 5), alternating with the others in one sitting so that the load
of the machine falls on all alike; the median of the runs is reported:

- ``cpu_s``: user + system CPU of the process (``os.wait4``'s own rusage of
  that child, so a busy machine stretches its wall time, not this);
- ``wall_s``: its wall time;
- ``ratio_cpu_to_floor``: ``cpu_s`` divided by that of the import floor,
  ``python -c "import pydantic, yaml"``, measured in the same run;
- ``peak_mib``: the child's peak resident memory (``ru_maxrss``).

``import pydantic`` is lazy (pydantic 2 imports its model machinery on first
use), so the floor the issue names is cheaper than what any pydantic model
costs; ``import_floor_models`` (``from pydantic import BaseModel`` and yaml:
the machinery loaded, no model built) and ``ratio_cpu_to_models_floor`` are
printed beside it for scale. The targets use the named floor.

Commands: ``--help``; ``validate`` of one mission (course D); ``validate``
of 100 missions in one process (copies of the examples); ``graph`` of
course D; ``dry-run missions/course-D.yaml --quiet`` (into a fresh run
directory each time). The targets (issue 25) are in the document under
``targets`` and ``meets``; nothing here fails on them.

Usage: ``python bench/bench_startup.py [--runs N]``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parent.parent
MISSION = ROOT / "missions" / "course-D.yaml"

#: issue 25's targets, in the benchmark, not in tests
TARGETS = {
    "validate_one_cpu_s": 0.35,
    "validate_one_ratio_cpu_to_floor": 1.5,
    "help_cpu_s": 0.2,
    "validate_100_cpu_s": 2.0,
    "peak_mib": 70.0,
    "dry_run_course_d_cpu_s": 0.8,
}


#: the children run as an installed package does: byte-compiled (pip compiles on install). With
#: PYTHONDONTWRITEBYTECODE set, every process would compile the package's sources again (~0.1 s of
#: CPU for validate); an uncounted first round writes the caches.
_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def _run(argv: list[str], cwd: Path) -> dict[str, float]:
    """One whole process: its CPU (its own rusage, from wait4), wall time and peak memory."""
    t = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=_ENV)
    _pid, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode not in (0,):
        raise SystemExit(f"{' '.join(argv)} exited {proc.returncode}")
    return {"cpu_s": usage.ru_utime + usage.ru_stime, "wall_s": wall, "peak_mib": usage.ru_maxrss / 1024}


def _missions(folder: Path, n: int) -> list[str]:
    """``n`` mission files: the examples copied round-robin (with their pipe files beside them)."""
    examples = sorted((ROOT / "missions").glob("*.yaml"))
    shutil.copytree(ROOT / "missions" / "pipes", folder / "pipes")
    out = []
    for i in range(n):
        src = examples[i % len(examples)]
        dst = folder / f"{i:03d}-{src.name}"
        dst.write_bytes(src.read_bytes())
        out.append(str(dst))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7, help="runs of each command (at least 5)")
    args = ap.parse_args()
    runs = max(5, args.runs)
    cli = [sys.executable, "-m", "airo_mission.cli"]
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        many = _missions(work / "many", 100)
        commands: dict[str, list[str]] = {
            "import_floor": [sys.executable, "-c", "import pydantic, yaml"],
            "import_floor_models": [sys.executable, "-c", "from pydantic import BaseModel; import yaml"],
            "help": [*cli, "--help"],
            "validate_one": [*cli, "validate", str(MISSION)],
            "validate_100": [*cli, "validate", *many],
            "graph": [*cli, "graph", str(MISSION)],
            "dry_run_course_d": [*cli, "dry-run", str(MISSION), "--quiet", "--out"],
        }
        got: dict[str, list[dict[str, float]]] = {name: [] for name in commands}
        for name, argv in commands.items():  # the warm-up round: byte-code caches written, not counted
            _run([*argv, str(work / "warm-up")] if name == "dry_run_course_d" else argv, work)
        for r in range(runs):
            for name, argv in commands.items():  # alternating: the load falls on all alike
                if name == "dry_run_course_d":
                    argv = [*argv, str(work / f"run{r}")]
                got[name].append(_run(argv, work))
    doc: dict[str, Any] = {"runs": runs, "python": sys.version.split()[0], "load_average": os.getloadavg(),
                           "byte_compiled": True}
    floor_cpu = statistics.median(g["cpu_s"] for g in got["import_floor"])
    models_cpu = statistics.median(g["cpu_s"] for g in got["import_floor_models"])
    for name, samples in got.items():
        cpu = statistics.median(g["cpu_s"] for g in samples)
        doc[name] = {
            "cpu_s": round(cpu, 4),
            "wall_s": round(statistics.median(g["wall_s"] for g in samples), 4),
            "ratio_cpu_to_floor": round(cpu / floor_cpu, 3),
            "ratio_cpu_to_models_floor": round(cpu / models_cpu, 3),
            "peak_mib": round(max(g["peak_mib"] for g in samples), 1),
        }
    peak = max(doc[name]["peak_mib"] for name in commands if not name.startswith("import_floor"))
    doc["targets"] = TARGETS
    doc["meets"] = {
        "validate_one_cpu_s": doc["validate_one"]["cpu_s"] <= TARGETS["validate_one_cpu_s"],
        "validate_one_ratio_cpu_to_floor":
            doc["validate_one"]["ratio_cpu_to_floor"] <= TARGETS["validate_one_ratio_cpu_to_floor"],
        "help_cpu_s": doc["help"]["cpu_s"] <= TARGETS["help_cpu_s"],
        "validate_100_cpu_s": doc["validate_100"]["cpu_s"] <= TARGETS["validate_100_cpu_s"],
        "peak_mib": peak <= TARGETS["peak_mib"],
        "dry_run_course_d_cpu_s": doc["dry_run_course_d"]["cpu_s"] <= TARGETS["dry_run_course_d_cpu_s"],
    }
    print(json.dumps(doc, indent=2))


if __name__ == "__main__":
    main()
