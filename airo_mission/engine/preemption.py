"""Pre-emption as data: for each step kind and phase, what an operator command does there.

A node (a step, or one of its phases) declares, per command that changes
what the robot does (``hold``, ``abort``, ``retry``, ``skip``, ``switch``),
one :class:`Preempt`:

- ``now``: the command's edge fires at the next tick (the executor
  terminates what is running, innermost first, and enters the destination);
- ``after``: accepted, but the phase first finishes what it is doing (the
  T-branch traverse finishes its trajectory under angle control: backing out
  with the head in the side opening over-torques the joint); the edge fires
  when the phase ends, from the phase the step is in then;
- ``refuse``: refused, with the physical reason.

The operator's decision (:func:`airo_mission.engine.operator.refusal`), the
live view's and the console's list of available commands and what the
executor does all read the same declaration, so a command shown as available
is one that is safe to carry out there. ``brake``, ``note``, ``resume`` and
``jog`` do not pre-empt a node (docs/operating.md).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

__all__ = ["Preempt", "NOW", "after", "refuse", "PREEMPTING", "default_preempt"]

#: The commands whose effect depends on the node and phase.
PREEMPTING = ("hold", "abort", "retry", "skip", "switch")


@dataclass(frozen=True)
class Preempt:
    """How one command pre-empts one phase: ``now``, ``after`` the phase's own end, or ``refuse`` (``why``)."""

    when: str
    why: str = ""

    @property
    def refused(self) -> bool:
        return self.when == "refuse"

    @property
    def deferred(self) -> bool:
        return self.when == "after"


NOW = Preempt("now")


def after(why: str) -> Preempt:
    return Preempt("after", why)


def refuse(why: str) -> Preempt:
    return Preempt("refuse", why)


def default_preempt(
    command: str, kind: str, phase: str | None, retry_phases: frozenset[str],
    declared: Mapping[str, Mapping[str, Preempt]],
) -> Preempt:
    """``command`` in ``phase`` of a ``kind`` step: its declaration, else the defaults below.

    Defaults: ``hold``, ``abort`` and ``skip`` at once (``skip`` is then
    subject to ``operator.allow_skip``); ``retry`` at once from a phase whose
    failures back off (the step's ``retryable`` sources), refused elsewhere;
    ``switch`` refused (only a T-branch approach declares it).
    """
    for key in (phase or "", "*"):
        table = declared.get(key)
        if table is not None and command in table:
            return table[command]
    if command == "retry":
        return NOW if phase in retry_phases else refuse(f"no retry from {kind} {phase or ''}".rstrip())
    if command == "switch":
        return refuse("switch works only in a T-branch approach")
    return NOW
