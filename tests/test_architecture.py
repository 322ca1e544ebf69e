"""The package's shape: no import cycle (imports inside functions count), no module over 400 lines.

A cycle hidden behind an import inside a function (or a re-export) is still a
cycle: the runner must not know the session that builds it, the reducer must
not know the runner. ``TYPE_CHECKING`` imports do not count (they never run).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "airo_mission"
MAX_LINES = 400


def _modules() -> dict[str, Path]:
    mods = {}
    for f in PACKAGE.rglob("*.py"):
        parts = f.relative_to(PACKAGE.parent).with_suffix("").parts
        mods[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = f
    return mods


def import_graph() -> dict[str, set[str]]:
    """module → the airo_mission modules it imports anywhere in its body (TYPE_CHECKING blocks aside)."""
    mods = _modules()
    graph: dict[str, set[str]] = {}
    for name, path in mods.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        skip: set[int] = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
                skip.update(id(n) for n in ast.walk(node))
        base = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        out: set[str] = set()
        for node in ast.walk(tree):
            if id(node) in skip:
                continue
            if isinstance(node, ast.Import):
                out.update(a.name for a in node.names)
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    mod = ".".join(base[: len(base) - node.level + 1] + ([node.module] if node.module else []))
                else:
                    mod = node.module or ""
                out.add(mod)
                out.update(f"{mod}.{a.name}" for a in node.names)
        graph[name] = {d for d in out if d in mods and d != name and not d.startswith(name + ".")}
    return graph


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    cycles: list[list[str]] = []
    state: dict[str, int] = {}

    def visit(v: str, path: list[str]) -> None:
        state[v] = 1
        path.append(v)
        for w in sorted(graph[v]):
            if state.get(w) == 1:
                cycles.append(path[path.index(w):] + [w])
            elif w not in state:
                visit(w, path)
        path.pop()
        state[v] = 2

    for v in sorted(graph):
        if v not in state:
            visit(v, [])
    return cycles


def test_the_cycle_finder_finds_a_cycle_through_a_function_import() -> None:
    # the check itself must be able to fail
    assert find_cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c", "a"]]
    assert find_cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle_in_the_package() -> None:
    cycles = find_cycles(import_graph())
    assert not cycles, "import cycles:\n" + "\n".join(" -> ".join(c) for c in cycles[:10])


def test_the_engine_imports_point_one_way() -> None:
    graph = import_graph()
    # session -> runner -> (steps, safety) -> (detection, control, robot); never back
    assert "airo_mission.engine.runner" in graph["airo_mission.engine.session"]
    for low in ("airo_mission.engine.runner", "airo_mission.engine.reducer", "airo_mission.engine.steps.tbranch"):
        assert "airo_mission.engine.session" not in graph[low]
    assert "airo_mission.engine.runner" not in graph["airo_mission.engine.reducer"]
    backends = [m for m in graph if m.startswith("airo_mission.backends")]
    assert all(not any(d.startswith("airo_mission.engine") for d in graph[m]) for m in backends)


@pytest.mark.parametrize("path", sorted(PACKAGE.rglob("*.py")), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_module_over_400_lines(path: Path) -> None:
    lines = len(path.read_text(encoding="utf-8").splitlines())
    assert lines <= MAX_LINES, f"{path.relative_to(PACKAGE)} has {lines} lines: two ideas in one module?"
