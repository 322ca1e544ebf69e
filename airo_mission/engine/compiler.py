"""Mission → state machine as data (the ``states``/``transitions`` shape of ``transitions``).

Top-level states: ``idle``, one state per step (``step0`` … ``stepN``; a step
with phases is a compound state, e.g. ``step1_approach``), ``completed``,
``aborted``, ``faulted``, ``interrupted``, and ``aborting`` when the mission
says ``on_abort: return`` (it drives back to the entry, then ``aborted``).
One trigger per outcome, normal and abnormal (a fault, a signal, the mission
timeout, the operator's abort / retry / skip / brake, a hold timeout); the
data holds no callables: the executor's table (engine/executor.py) and the
diagram (engine/machine.py) are built from the same spec.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from airo_mission.engine.steps.base import StepSpec

__all__ = [
    "MachineSpec",
    "compile_spec",
    "step_state",
    "FINAL_STATES",
    "BEGIN",
    "FAULT",
    "INTERRUPT",
    "MISSION_TIMEOUT",
    "OPERATOR_ABORT",
    "OPERATOR_RETRY",
    "OPERATOR_SKIP",
    "OPERATOR_BRAKE",
    "HOLD_TIMEOUT",
    "RETURNED",
    "CAN_RETRY",
]

BEGIN = "begin"
FAULT = "fault"
INTERRUPT = "interrupt"
MISSION_TIMEOUT = "mission_timeout"
#: The operator's ``abort`` (to ``aborted``, or ``aborting`` with ``on_abort: return``).
OPERATOR_ABORT = "operator_abort"
#: The operator's ``retry``: from a phase that can fail into the back-off, while attempts remain.
OPERATOR_RETRY = "operator_retry"
#: The operator's ``skip``: the step ends as ``skipped`` and the mission goes on.
OPERATOR_SKIP = "operator_skip"
#: The operator's ``brake``: BRAKE now, the run ends ``aborted`` where it is.
OPERATOR_BRAKE = "operator_brake"
#: A hold nobody resumed within ``operator.max_hold_s``: braked, ``aborted``.
HOLD_TIMEOUT = "hold_timeout"
RETURNED = "returned"
RETURN_STALLED = "return_stalled"
#: Name of the condition (a model method) guarding retry transitions.
CAN_RETRY = "can_retry"
FINAL_STATES = ("completed", "aborted", "faulted", "interrupted")


def step_state(index: int) -> str:
    return f"step{index}"


@dataclass
class MachineSpec:
    """Plain data for ``HierarchicalMachine(states=..., transitions=..., initial=...)``."""

    states: list[Any]
    transitions: list[dict[str, Any]]
    initial: str = "idle"
    #: step index → its StepSpec (for binding callbacks)
    steps: dict[int, StepSpec] = field(default_factory=dict)


def _step_edges(name: str, spec: StepSpec, after: str, abort_dest: str) -> list[dict[str, Any]]:
    """The edges out of one step's state and its phases (normal, retry, operator, mission timeout)."""
    transitions: list[dict[str, Any]] = [{"trigger": spec.success, "source": name, "dest": after}]
    for trigger, src, dst in spec.internal:
        transitions.append({"trigger": trigger, "source": f"{name}_{src}", "dest": f"{name}_{dst}"})
    for trigger, src in spec.retryable:
        source = f"{name}_{src}"
        if spec.retry_phase:
            transitions.append({"trigger": trigger, "source": source, "dest": f"{name}_{spec.retry_phase}",
                                "conditions": [CAN_RETRY]})
        transitions.append({"trigger": trigger, "source": source, "dest": abort_dest})
    for trigger in spec.failures:
        transitions.append({"trigger": trigger, "source": name, "dest": abort_dest})
    transitions.append({"trigger": MISSION_TIMEOUT, "source": name, "dest": abort_dest})
    transitions.append({"trigger": OPERATOR_ABORT, "source": name, "dest": abort_dest})
    transitions.append({"trigger": OPERATOR_SKIP, "source": name, "dest": after})
    if spec.retry_phase:
        for src in dict.fromkeys(src for _, src in spec.retryable):
            transitions.append({"trigger": OPERATOR_RETRY, "source": f"{name}_{src}",
                                "dest": f"{name}_{spec.retry_phase}", "conditions": [CAN_RETRY]})
    return transitions


def compile_spec(specs: Sequence[tuple[str, StepSpec]], *, on_abort: str = "stop") -> MachineSpec:
    """Build the machine data for steps given as ``(kind, StepSpec)`` in mission order."""
    abort_dest = "aborting" if on_abort == "return" else "aborted"
    states: list[Any] = ["idle"]
    transitions: list[dict[str, Any]] = []
    n = len(specs)
    live = ["idle"]
    for i, (_kind, spec) in enumerate(specs):
        name = step_state(i)
        live.append(name)
        if spec.phases:
            states.append({"name": name, "children": list(spec.phases), "initial": spec.phases[0]})
        else:
            states.append(name)
        after = step_state(i + 1) if i + 1 < n else "completed"
        transitions.extend(_step_edges(name, spec, after, abort_dest))
    transitions.insert(0, {"trigger": BEGIN, "source": "idle", "dest": step_state(0) if n else "completed"})
    if abort_dest == "aborting":
        states.append("aborting")
        live.append("aborting")
        transitions.append({"trigger": RETURNED, "source": "aborting", "dest": "aborted"})
        transitions.append({"trigger": RETURN_STALLED, "source": "aborting", "dest": "aborted"})
        transitions.append({"trigger": MISSION_TIMEOUT, "source": "aborting", "dest": "aborted"})
    states.extend(FINAL_STATES)
    for source in live:
        transitions.append({"trigger": FAULT, "source": source, "dest": "faulted"})
        transitions.append({"trigger": INTERRUPT, "source": source, "dest": "interrupted"})
        transitions.append({"trigger": OPERATOR_BRAKE, "source": source, "dest": "aborted"})
        transitions.append({"trigger": HOLD_TIMEOUT, "source": source, "dest": "aborted"})
    return MachineSpec(
        states=states,
        transitions=transitions,
        steps={i: spec for i, (_k, spec) in enumerate(specs)},
    )
