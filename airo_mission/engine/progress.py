"""A resumed node's progress: what remains of the step a run was stopped in (no engine imports)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["Progress"]


@dataclass(frozen=True)
class Progress:
    """How far a resumed node had got when its run stopped: given to the step before it is entered.

    A step goes on with what remains of it, by chainage and time, from where
    the robot is now (docs/engine.md, "Checkpoint and resume"): a straight
    stopped 8 m into 15 m drives 7 m more. ``done_m`` is measured from the
    start of ``phase`` (of the step for a step without phases), along the
    phase's own direction (a back-off counts metres reversed); ``done_s`` is
    the time already spent there (an inspection's dwell). A step kind that
    does not read it (a plugin) starts again from its beginning.
    """

    attempt: int = 1
    #: the phase to enter (None: the step's first one); a tbranch stopped mid-traverse gets "backoff"
    phase: str | None = None
    #: the phase (or plain step) the run was stopped in
    stopped_phase: str | None = None
    done_m: float = 0.0
    done_s: float = 0.0
    #: the attempt already ended in the record (a retry's back-off): no second attempt_started for it
    attempt_ended: bool = False
    #: what the stopped segment already recorded of the step (``inspection_started``, ``capture``)
    recorded: frozenset[str] = frozenset()
    #: the step's own state at the attempt's latest checkpoint (``step_state``: a T-branch's search window and
    #: back-off target), JSON; None when the attempt had none (it is rebuilt from the mission)
    state: dict[str, Any] | None = None
