"""The package's shape: no import cycle (imports inside functions count), no tangled function.

A module's length is no measure of its tangle, a function's McCabe complexity
is: the limit is :data:`MAX_COMPLEXITY` per function (the project's charter),
checked over the whole package (:data:`COMPLEXITY_SCOPE`); ruff's ``C901`` at the same
limit runs in CI too (it counts a nested function apart, this measure counts it in, as
the before-stop hook does).

A cycle hidden behind an import inside a function (or a re-export) is still a
cycle: the runner must not know the session that builds it, the reducer must
not know the runner. ``TYPE_CHECKING`` imports do not count (they never run).
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "airo_mission"
MAX_COMPLEXITY = 15
#: the packages whose functions are held to MAX_COMPLEXITY (relative to airo_mission/): all of it
COMPLEXITY_SCOPE = ("",)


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


def complexity(fn: ast.FunctionDef | ast.AsyncFunctionDef) -> int:
    """McCabe complexity as the project's before-stop hook computes it (nested functions count in).

    1 + if/for/while/ifexp/except/assert/match_case + (boolean operands - 1) + (comprehension ifs + 1).
    """
    n = 1
    for x in ast.walk(fn):
        if isinstance(x, ast.If | ast.For | ast.AsyncFor | ast.While | ast.IfExp | ast.ExceptHandler | ast.Assert):
            n += 1
        elif isinstance(x, ast.BoolOp):
            n += len(x.values) - 1
        elif isinstance(x, ast.comprehension):
            n += len(x.ifs) + 1
        elif isinstance(x, ast.match_case):
            n += 1
    return n


def test_the_complexity_measure_counts_branches() -> None:
    # the check itself must be able to fail
    src = (
        "def f(a, b):\n"
        "    if a and b or a:\n"
        "        return [x for x in a if x if x > 1]\n"
        "    for x in b:\n"
        "        try:\n"
        "            pass\n"
        "        except ValueError:\n"
        "            pass\n"
        "    return 1 if a else 2\n"
    )
    fn = ast.parse(src).body[0]
    assert isinstance(fn, ast.FunctionDef)
    # 1 + if + (3 operands of two BoolOps: 1 + 1) + comprehension (2 ifs + 1) + for + except + ifexp
    assert complexity(fn) == 1 + 1 + 2 + 3 + 1 + 1 + 1


def _scoped_files() -> list[Path]:
    return sorted(f for scope in COMPLEXITY_SCOPE for f in (PACKAGE / scope).rglob("*.py"))


@pytest.mark.parametrize("path", _scoped_files(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_function_over_the_complexity_limit(path: Path) -> None:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    tangled = [
        f"{node.name} (line {node.lineno}): {complexity(node)}"
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and complexity(node) > MAX_COMPLEXITY
    ]
    assert not tangled, f"{path.relative_to(PACKAGE)}: over McCabe {MAX_COMPLEXITY}: {', '.join(tangled)}"
