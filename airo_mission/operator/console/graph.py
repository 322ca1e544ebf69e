"""The state graph the console draws: the compiled machine's states and transitions, and its Mermaid text.

The page renders the states as a nested list with the current one
highlighted (no Mermaid JS: the field laptop may be offline and nothing
comes from a CDN); the Mermaid text is there to copy into a document.
"""

from __future__ import annotations

from typing import Any

__all__ = ["graph_doc", "graph_from_record"]


def graph_doc(spec: Any, kinds: list[str], title: str) -> dict[str, Any]:
    """The ``/api/graph`` document of a compiled machine (``plan.spec``)."""
    from airo_mission.engine.machine import mermaid

    labels = {f"step{i}": f"step{i} {kind}" for i, kind in enumerate(kinds)}
    states = []
    for state in spec.states:
        name = state if isinstance(state, str) else state["name"]
        children = [] if isinstance(state, str) else [f"{name}_{c}" if isinstance(c, str) else f"{name}_{c['name']}"
                                                      for c in state.get("children", [])]
        states.append({"name": name, "label": labels.get(name, name), "children": children})
    transitions = []
    seen = set()
    for t in spec.transitions:
        sources = t["source"] if isinstance(t["source"], list) else [t["source"]]
        for source in sources:
            key = (str(source), str(t["trigger"]), str(t["dest"]))
            if key not in seen:
                seen.add(key)
                transitions.append({"from": key[0], "trigger": key[1], "to": key[2]})
    return {"states": states, "transitions": transitions, "mermaid": mermaid(spec, title=title, labels=labels)}


def graph_from_record(rows_states: list[str], transitions: list[tuple[str, str, str]], kinds: list[str]
                      ) -> dict[str, Any]:
    """A graph of the states a recorded run went through (when its mission no longer compiles here).

    ``transitions``: the run's (from, trigger, to), as its one fold has them (``RunView.transitions``).
    """
    order: list[str] = []
    for name in ["idle", *rows_states, *(to for _f, _t, to in transitions)]:
        if name not in order:
            order.append(name)
    tops: dict[str, list[str]] = {}
    for name in order:
        top = name.split("_", 1)[0] if name.startswith("step") else name
        tops.setdefault(top, [])
        if top != name:
            tops[top].append(name)
    labels = {f"step{i}": f"step{i} {kind}" for i, kind in enumerate(kinds)}
    transitions_doc = [{"from": k[0], "trigger": k[1], "to": k[2]} for k in dict.fromkeys(transitions)]
    text = "stateDiagram-v2\n" + "".join(f"  {t['from']} --> {t['to']}: {t['trigger']}\n" for t in transitions_doc)
    return {"states": [{"name": n, "label": labels.get(n, n), "children": c} for n, c in tops.items()],
            "transitions": transitions_doc, "mermaid": text}
