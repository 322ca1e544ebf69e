"""The balance invariant of a run's events, shared by the lifecycle tests.

Every ``step_entered`` has exactly one ``step_ended`` after it, every
``attempt_started`` one ``attempt_ended``, every ``phase_entered`` one
``phase_ended`` (same step, same attempt / phase), each end with a
non-empty reason (and trigger where the event has one); nothing ends that
did not start; ``run_ended`` is the last event and comes once; event times
never run back.
"""

from __future__ import annotations

from typing import Any

from airo_mission.campaign.trial import ATTEMPT_CAUSES, record_from_run, tee_order
from airo_mission.engine.session import RunResult
from airo_mission.engine.view import RunView
from airo_mission.mission.loader import LoadedMission

#: start event → (end event, the fields that identify the thing, the fields its end must fill)
PAIRS: dict[str, tuple[str, tuple[str, ...], tuple[str, ...]]] = {
    "step_entered": ("step_ended", ("step",), ("reason", "result")),
    "attempt_started": ("attempt_ended", ("step", "attempt"), ("reason", "trigger")),
    "phase_entered": ("phase_ended", ("step", "phase"), ("reason", "trigger")),
}
ENDS = {end: start for start, (end, _k, _f) in PAIRS.items()}


def balance_problems(events: list[dict[str, Any]]) -> list[str]:
    """What breaks the invariant in ``events`` (one run segment, in the order recorded); empty: balanced."""
    problems: list[str] = []
    open_: dict[tuple[Any, ...], int] = {}
    last_t = -float("inf")
    for i, e in enumerate(events):
        name = e.get("event")
        t = e.get("t_s")
        if isinstance(t, int | float):
            if t < last_t - 1e-9:
                problems.append(f"#{i} {name} at {t} s after an event at {last_t} s")
            last_t = max(last_t, t)
        if name in PAIRS:
            _end, keys, _fields = PAIRS[name]
            key = (name, *(e.get(k) for k in keys))
            if key in open_:
                problems.append(f"#{i} {name} {key[1:]} again before its end (opened at #{open_[key]})")
            open_[key] = i
        elif name in ENDS:
            start = ENDS[name]
            _end, keys, fields = PAIRS[start]
            key = (start, *(e.get(k) for k in keys))
            if key not in open_:
                problems.append(f"#{i} {name} {key[1:]} without a start")
            open_.pop(key, None)
            problems.extend(f"#{i} {name} {key[1:]} has no {f}" for f in fields if not e.get(f))
    problems.extend(f"{key[0]} {key[1:]} (#{i}) never ended" for key, i in open_.items())
    ended = [i for i, e in enumerate(events) if e.get("event") == "run_ended"]
    if len(ended) != 1 or ended[0] != len(events) - 1:
        problems.append(f"run_ended at {ended} of {len(events)} events (once, last)")
    return problems


#: the end triggers of an attempt that a fault or stop of the run ended (not its step's own failure event)
INCIDENT_ENDS = frozenset({"fault", "interrupt", "hold_timeout", "operator_brake"})


def campaign_problems(loaded: LoadedMission, result: RunResult, view: RunView) -> list[str]:
    """The campaign's record of a run (attempts, one cause per failed attempt, passed) against the fold's."""
    rec = record_from_run(result.summary, result.ground_truth or {}, result.events, tees=tee_order(loaded))
    out = []
    for o in rec.tbranches:
        attempts = view.step_attempts(o.step_index)
        failed = [a for a in attempts if a.failed]
        if o.attempts != len(attempts) or len(o.attempt_causes) != len(failed):
            out.append(f"campaign step {o.step_index}: {o.attempts} attempts, causes {o.attempt_causes}; "
                       f"the fold: {len(attempts)} attempts, {len(failed)} failed")
        for a, cause in zip(failed, o.attempt_causes, strict=False):
            if cause not in ATTEMPT_CAUSES or (a.end_trigger == "missed_junction") != (cause == "missed_junction"):
                out.append(f"campaign: attempt {a.attempt} of step {a.step} ended by {a.end_trigger}, cause {cause}")
        if o.passed != (bool(attempts) and attempts[-1].succeeded is True):
            out.append(f"campaign step {o.step_index} passed={o.passed}, the fold's last attempt {attempts[-1:]}")
    return out


def coherence_problems(view: RunView) -> list[str]:
    """Every failed attempt ended by its own failure event or by a fault or stop of the run."""
    out = []
    for a in view.attempts:
        if not a.failed:
            continue
        if a.end_trigger in INCIDENT_ENDS:
            if not view.incidents:
                out.append(f"step {a.step} attempt {a.attempt} ended by {a.end_trigger}, no fault or stop listed")
        elif a.failure is None or a.failure.name != a.end_trigger:
            out.append(f"step {a.step} attempt {a.attempt} ended by {a.end_trigger}, its failure {a.failure}")
    return out
