"""Mission → machine data, the running machine's retry routing, and the Mermaid diagram."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from airo_mission.cli import main
from airo_mission.engine.compiler import compile_spec
from airo_mission.engine.machine import build_machine, mermaid
from airo_mission.engine.plan import make_plan
from airo_mission.engine.steps.bend import BendBehaviour
from airo_mission.engine.steps.straight import StraightBehaviour
from airo_mission.engine.steps.tbranch import TBranchBehaviour
from airo_mission.errors import ConfigError, UnknownNameError
from airo_mission.mission.loader import load_mission

MISSIONS = Path(__file__).resolve().parent.parent / "missions"

TBRANCH_MISSION = """\
version: 1
name: tb
pipe: courses/D
on_abort: {on_abort}
steps:
  - straight: {{distance_m: 0.25}}
  - tbranch:
      exit: branch
      detector: {{moving_average: {{threshold_deg: 1.0}}}}
      retry: {{attempts: 3, backoff_m: 0.2}}
  - straight: {{distance_m: 0.3}}
"""


def _write(tmp_path: Path, text: str, name: str = "m.yaml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _names(states: list[Any]) -> list[str]:
    return [s if isinstance(s, str) else s["name"] for s in states]


def test_top_level_states_and_tbranch_children() -> None:
    spec = compile_spec([("straight", StraightBehaviour.spec), ("tbranch", TBranchBehaviour.spec)])
    assert _names(spec.states) == ["idle", "step0", "step1", "completed", "aborted", "faulted", "interrupted"]
    step1 = spec.states[2]
    assert step1["children"] == ["approach", "traverse", "settle", "backoff"]
    triggers = {(t["trigger"], t["source"], t["dest"]) for t in spec.transitions}
    assert ("begin", "idle", "step0") in triggers
    assert ("done", "step0", "step1") in triggers
    assert ("junction_detected", "step1_approach", "step1_traverse") in triggers
    assert ("missed_junction", "step1_approach", "step1_backoff") in triggers
    assert ("missed_junction", "step1_approach", "aborted") in triggers
    assert ("settled", "step1", "completed") in triggers
    # the retry transition comes first and is guarded
    retry = [t for t in spec.transitions if t["trigger"] == "missed_junction"]
    assert retry[0]["dest"] == "step1_backoff" and retry[0]["conditions"] == ["can_retry"]


def test_on_abort_return_adds_the_aborting_state() -> None:
    spec = compile_spec([("bend", BendBehaviour.spec)], on_abort="return")
    assert "aborting" in _names(spec.states)
    dests = {t["dest"] for t in spec.transitions if t["source"] == "step0" and t["trigger"] == "stalled"}
    assert dests == {"aborting"}
    assert {"trigger": "returned", "source": "aborting", "dest": "aborted"} in spec.transitions


class _Hooks:
    """Records the callbacks the machine makes (the runner's hook interface)."""

    def __init__(self, retry: bool) -> None:
        self.retry = retry
        self.calls: list[tuple[Any, ...]] = []
        self.error: BaseException | None = None

    def enter_step(self, index: int, event: Any) -> None:
        self.calls.append(("enter", index))

    def exit_step(self, index: int, event: Any) -> None:
        self.calls.append(("exit", index))

    def enter_phase(self, index: int, phase: str, event: Any) -> None:
        self.calls.append(("phase", index, phase))

    def enter_special(self, name: str, event: Any) -> None:
        self.calls.append(("special", name))

    def can_retry(self, event: Any) -> bool:
        return self.retry

    def machine_exception(self, event: Any) -> None:
        self.error = event.error


@pytest.mark.parametrize("retry, expected", [(True, "step1_backoff"), (False, "aborted")])
def test_failures_retry_while_attempts_remain(retry: bool, expected: str) -> None:
    spec = compile_spec([("straight", StraightBehaviour.spec), ("tbranch", TBranchBehaviour.spec)])
    hooks = _Hooks(retry)
    _machine, model = build_machine(spec, hooks)
    for trigger in ("begin", "done", "missed_junction"):
        model.trigger(trigger)
    assert model.state == expected
    # the step is entered before its first phase
    assert hooks.calls.index(("enter", 1)) < hooks.calls.index(("phase", 1, "approach"))
    if retry:
        model.trigger("backed_off")
        assert model.state == "step1_approach"
        assert hooks.calls.count(("phase", 1, "approach")) == 2
        assert hooks.calls.count(("enter", 1)) == 1  # sub-state changes do not re-enter the step


def test_exceptions_in_callbacks_reach_on_exception() -> None:
    spec = compile_spec([("straight", StraightBehaviour.spec)])
    hooks = _Hooks(True)

    def boom(index: int, event: Any) -> None:
        raise RuntimeError("enter failed")

    hooks.enter_step = boom  # type: ignore[method-assign]
    _machine, model = build_machine(spec, hooks)
    model.trigger("begin")
    assert isinstance(hooks.error, RuntimeError)


def test_plan_resolves_steps_and_rejects_bad_detectors(tmp_path: Path) -> None:
    loaded = load_mission(_write(tmp_path, TBRANCH_MISSION.format(on_abort="stop")))
    plan = make_plan(loaded)
    assert plan.kinds == ["straight", "tbranch", "straight"]
    with pytest.raises(UnknownNameError, match="did you mean 'moving_average'"):
        make_plan(loaded, detector_override={"moving_averag": {}})
    with pytest.raises(ConfigError, match="threshold_deg"):
        make_plan(loaded, detector_override={"moving_average": {"threshold_deg": -1}})


def test_mermaid_diagram_of_course_d() -> None:
    plan = make_plan(load_mission(MISSIONS / "course-D.yaml"))
    text = mermaid(plan.spec, title="course-D")
    assert "stateDiagram-v2" in text
    assert "step1_approach --> step1_traverse: junction_detected" in text
    assert "step1_backoff --> step1_approach: backed_off" in text
    assert "Class " not in text


def test_graph_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["graph", str(MISSIONS / "course-D.yaml")])
    out = capsys.readouterr().out
    assert code == 0
    assert "\nstateDiagram-v2\n" in out
    assert 'state "step1 tbranch" as step1' in out
    bad = _write(tmp_path, "version: 1\nname: x\nsteps: []\n")
    assert main(["graph", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err
