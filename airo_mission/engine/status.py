"""Outcomes are values: a step's update returns a Status; its Outcome names the trigger.

RUNNING keeps the current state. SUCCESS and FAILURE end the current (sub-)
state; the step's :class:`Outcome` then names the trigger the runner fires
(``junction_detected``, ``missed_junction``, ``done``, ...) and a reason a
person can read. Faults are not outcomes: they are exceptions.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

__all__ = ["Status", "Outcome", "RUNNING"]


class Status(enum.Enum):
    RUNNING = "running"
    SUCCESS = "success"
    FAILURE = "failure"


#: ``Status.RUNNING`` for the per-tick paths: reading a member off an Enum class costs ~0.1 µs
#: (the metaclass's lookup), a module constant a tenth of that; every step returns it every tick
RUNNING = Status.RUNNING


@dataclass(frozen=True, slots=True)
class Outcome:
    """Why the current state ended: the trigger to fire and a human reason."""

    event: str
    reason: str = ""
    status: Status = Status.SUCCESS
    #: the operator ended the step with ``skip`` (its result is ``skipped``, the mission goes on)
    skipped: bool = False
