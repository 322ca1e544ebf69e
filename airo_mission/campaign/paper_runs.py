"""The simulated Table III courses, first attempt by first attempt, with why each failed.

Table III counts attempts; what a course's count depends on is the first
attempt of a fresh approach (the paper re-starts 0.2-0.3 m before the
junction). A trial here is a dry-run in memory of a course mission; its
first T-branch attempt is classified from the simulator's ground truth:

* ``passed``;
* ``sub_threshold``: the head lost its support and the detector never fired
  in that attempt (Δψ2 stayed under the threshold: the paper's D and H);
* ``late``, ``traction``, ``false_trigger``, ``tracking``: the simulator's
  verdict on the traverse that attempt started (docs/simulator.md, "What
  fails an attempt"); ``infeasible`` when the trajectory cannot take the head
  through the turn (:mod:`airo_mission.backends.sim.turn_feasibility`);
* ``other``: anything else (no contact loss, a timeout before the junction).

``values`` set declared unknowns of the profile (robot/provenance.py) for a
whole run: robot fields by name, ``approach_speed_mps`` on the mission. Seeds
are derived per (campaign seed, course, trial) with numpy's SeedSequence, so
a course's trials do not depend on which other courses run.
"""

from __future__ import annotations

import dataclasses
from collections import Counter
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from airo_mission.engine.view import fold
from airo_mission.engine.view_records import Attempt
from airo_mission.mission.loader import LoadedMission, load_mission

__all__ = [
    "FIRST_ATTEMPT_MODES", "first_attempt_mode", "apply_unknowns", "trial_seed", "run_course",
    "course_results", "default_missions", "course_letter",
]

FIRST_ATTEMPT_MODES = (
    "passed", "sub_threshold", "late", "traction", "false_trigger", "tracking", "infeasible", "roll", "other",
)
_MISSION_INPUTS = ("approach_speed_mps",)


COURSES = "ABCDEFGHIJ"
"""The courses of Table III (campaign/paper.py imports this module, not the other way round)."""


def course_letter(name: str) -> str | None:
    letter = name.rsplit("-", 1)[-1].upper()
    return letter if len(letter) == 1 and letter in COURSES else None


def default_missions() -> list[str]:
    """``missions/course-A.yaml`` … ``course-J.yaml`` of this repository."""
    repo = Path(__file__).resolve().parents[2]
    return [str(repo / "missions" / f"course-{c}.yaml") for c in COURSES]


def _first_window(attempts: Sequence[Attempt]) -> tuple[float, float]:
    """(start, end) of the first attempt of the first T-branch step: its arming to the next arming.

    ``attempts``: the run's one fold's (RunView, engine/view.py), as the campaign's other records read them.
    """
    armed = sorted(a.armed_t_s for a in attempts if a.armed_t_s is not None)
    if not armed:
        return (0.0, float("inf"))
    return (armed[0], armed[1] if len(armed) > 1 else float("inf"))


def first_attempt_mode(
    summary: Mapping[str, Any], events: Sequence[dict[str, Any]], ground_truth: Mapping[str, Any]
) -> str:
    """One of :data:`FIRST_ATTEMPT_MODES` for the run's first T-branch attempt."""
    step = next((s for s in summary.get("steps", []) if s.get("kind") == "tbranch"), None)
    if step is None:
        return "other"
    if step.get("result") == "completed" and int(step.get("attempts") or 0) == 1:
        return "passed"
    t0, t1 = _first_window(fold(events).attempts)
    traverses = _within(ground_truth.get("traverses"), t0, t1)
    if traverses:
        reason = str(traverses[0].get("reason"))
        # a traverse that passed the tee and a step that failed later: "other"
        return reason if reason in FIRST_ATTEMPT_MODES and not traverses[0].get("passed") else "other"
    return "sub_threshold" if _within(ground_truth.get("contact_losses"), t0, t1) else "other"


def _within(items: Sequence[Mapping[str, Any]] | None, t0: float, t1: float) -> list[Mapping[str, Any]]:
    return [x for x in items or [] if t0 <= float(x["t_s"]) < t1]


def apply_unknowns(loaded: LoadedMission, values: Mapping[str, float] | None) -> LoadedMission:
    """``loaded`` with declared unknowns set: robot fields by name, the approach speed on the mission."""
    if not values:
        return loaded
    from airo_mission.robot.params import apply_overrides

    robot_values = {k: float(v) for k, v in values.items() if k not in _MISSION_INPUTS}
    out = dataclasses.replace(loaded, robot=apply_overrides(loaded.robot, robot_values)) if robot_values else loaded
    if "approach_speed_mps" in values:
        control = out.mission.control.model_copy(update={"speed_mps": float(values["approach_speed_mps"])})
        out = dataclasses.replace(out, mission=out.mission.model_copy(update={"control": control}))
    return out


def trial_seed(campaign_seed: int, course: str, trial: int) -> int:
    ss = np.random.SeedSequence(entropy=int(campaign_seed), spawn_key=(ord(course[0]), int(trial)))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def run_course(path: str, values: Mapping[str, float] | None, seeds: Sequence[int]) -> list[str]:
    """First-attempt modes of one course mission for each trial seed (one process's batch)."""
    from airo_mission.engine.session import execute

    loaded = apply_unknowns(load_mission(path), values)
    modes = []
    for seed in seeds:
        result = execute(loaded, backend_name="sim", seed=seed, record=False)
        modes.append(first_attempt_mode(result.summary, result.events, result.ground_truth or {}))
    return modes


def course_results(
    files: Sequence[str],
    *,
    trials: int,
    seeds: Sequence[int] = (0,),
    jobs: int = 1,
    values: Mapping[str, float] | None = None,
) -> dict[str, dict[str, Any]]:
    """Per course letter: first attempts ``passed`` of ``n`` and the counts by mode (``modes``)."""
    tasks: list[tuple[str, str, list[int]]] = []
    for f in files:
        letter = course_letter(Path(f).stem)
        if letter is None:
            continue
        for s in seeds:
            chunk = max(1, trials // max(1, jobs))
            all_seeds = [trial_seed(s, letter, t) for t in range(trials)]
            tasks += [(letter, f, all_seeds[i:i + chunk]) for i in range(0, trials, chunk)]
    counts: dict[str, Counter[str]] = {}
    if jobs <= 1:
        outs = [run_course(f, values, ss) for _, f, ss in tasks]
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            outs = list(pool.map(run_course, [t[1] for t in tasks], [values] * len(tasks), [t[2] for t in tasks]))
    for (letter, _, _), modes in zip(tasks, outs, strict=True):
        counts.setdefault(letter, Counter()).update(modes)
    return {
        c: {"passed": n["passed"], "n": sum(n.values()), "modes": {m: n[m] for m in FIRST_ATTEMPT_MODES}}
        for c, n in sorted(counts.items())
    }
