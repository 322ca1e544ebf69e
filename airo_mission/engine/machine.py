"""The running state machine: the compiled data plus callbacks into the runner.

``transitions`` options follow LIBRARY-NOTES.md: no automatic ``to_*``
transitions, queued triggers, ``send_event=True`` (every callback gets the
EventData), exceptions routed to ``on_exception`` (the runner turns them into
a fault). A trigger costs ~130 µs here, so the runner fires one only when a
state ends, never per tick. Diagrams come from the same data through
``HierarchicalGraphMachine`` with the Mermaid engine (no Graphviz).
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from functools import partial
from typing import Any, Protocol

from transitions.extensions import HierarchicalGraphMachine, HierarchicalMachine

from airo_mission.engine.compiler import CAN_RETRY, MachineSpec

__all__ = ["MachineHooks", "MachineModel", "build_machine", "mermaid"]


class MachineHooks(Protocol):
    def enter_step(self, index: int, event: Any) -> None: ...
    def exit_step(self, index: int, event: Any) -> None: ...
    def enter_phase(self, index: int, phase: str, event: Any) -> None: ...
    def enter_special(self, name: str, event: Any) -> None: ...
    def can_retry(self, event: Any) -> bool: ...
    def machine_exception(self, event: Any) -> None: ...


class MachineModel:
    """The model object ``transitions`` decorates (``state``, ``trigger``); nothing else on it."""

    state: str
    trigger: Callable[..., bool]

    def __init__(self, can_retry: Callable[[Any], bool]) -> None:
        self._can_retry = can_retry

    def can_retry(self, event: Any) -> bool:
        return self._can_retry(event)


def _bind(spec: MachineSpec, hooks: MachineHooks) -> list[Any]:
    states: list[Any] = []
    for state in copy.deepcopy(spec.states):
        name = state if isinstance(state, str) else state["name"]
        if name.startswith("step") and name[4:].isdigit():
            i = int(name[4:])
            entry: dict[str, Any] = {"name": name} if isinstance(state, str) else state
            entry["on_enter"] = [partial(hooks.enter_step, i)]
            entry["on_exit"] = [partial(hooks.exit_step, i)]
            if "children" in entry:
                entry["children"] = [
                    {"name": phase, "on_enter": [partial(hooks.enter_phase, i, phase)]}
                    for phase in entry["children"]
                ]
            states.append(entry)
        elif name != "idle":
            states.append({"name": name, "on_enter": [partial(hooks.enter_special, name)]})
        else:
            states.append(name)
    return states


def build_machine(spec: MachineSpec, hooks: MachineHooks) -> tuple[HierarchicalMachine, MachineModel]:
    model = MachineModel(hooks.can_retry)
    machine = HierarchicalMachine(
        model=model,
        states=_bind(spec, hooks),
        transitions=copy.deepcopy(spec.transitions),
        initial=spec.initial,
        auto_transitions=False,
        queued=True,
        send_event=True,
        ignore_invalid_triggers=False,
        on_exception=[hooks.machine_exception],
    )
    return machine, model


def mermaid(spec: MachineSpec, title: str | None = None, labels: dict[str, str] | None = None) -> str:
    """``stateDiagram-v2`` text of the compiled machine (no Graphviz needed).

    ``labels`` maps state names to display labels (``step1`` → ``step1 tbranch``).
    """

    class _Model:
        def can_retry(self, event: Any) -> bool:  # pragma: no cover - never called
            return True

    transitions = copy.deepcopy(spec.transitions)
    for t in transitions:
        if t.get("conditions"):
            t["conditions"] = [CAN_RETRY]
    graph = HierarchicalGraphMachine(
        model=_Model(),
        states=copy.deepcopy(spec.states),
        transitions=transitions,
        initial=spec.initial,
        auto_transitions=False,
        graph_engine="mermaid",
        show_conditions=True,
        title=title or "",
    )
    text: str = graph.get_graph().draw(None)
    # transitions 0.9.3 writes "Class x style"; Mermaid's keyword is lower-case "class".
    lines = []
    for line in text.splitlines():
        stripped = line.strip()
        if stripped.startswith("Class "):
            line = "  class " + stripped[6:]
        elif labels and stripped.startswith('state "'):
            name = stripped.split(" as ", 1)[-1]
            if name in labels:
                line = line.replace(f'"{name}"', f'"{labels[name]}"', 1)
        lines.append(line)
    return "\n".join(lines) + "\n"
