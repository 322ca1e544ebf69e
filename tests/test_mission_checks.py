"""Robot-dependent and plugin checks, against real registries with plugins added."""

from __future__ import annotations

from typing import Any

import pytest
from pydantic import BaseModel, ConfigDict, Field

from airo_mission.errors import MissionFileError
from airo_mission.mission.checks import Registries
from airo_mission.mission.loader import load_mission_text
from airo_mission.registry import BACKENDS, DETECTORS, STEPS, Registry


class WaitStep:
    """A plugin step kind: waits; its parameters are a pydantic model."""

    class Params(BaseModel):
        model_config = ConfigDict(extra="forbid")
        seconds_s: float = Field(gt=0)


class LoopbackBackend:
    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        port: int = Field(ge=1, le=65535)


def _registries() -> Registries:
    return Registries(
        Registry(BACKENDS, "backend", {"loopback": LoopbackBackend}),
        Registry(STEPS, "step", {"wait": WaitStep, "broken_step": "no_such_module_xyz:Step"}),
        Registry(DETECTORS, "detector", {"broken": "no_such_module_xyz:Detector"}),
    )


def _errors(text: str) -> list[tuple[int, int, str, str]]:
    try:
        load_mission_text(text, "m.yaml", registries=_registries())
    except MissionFileError as exc:
        return [(e.line, e.column, e.path, e.message) for e in exc.errors]
    return []


HEAD = "version: 1\nname: x\n"


def test_plugin_step_and_backend_params_are_checked() -> None:
    ok = HEAD + "backend: {loopback: {port: 9000}}\nsteps:\n  - wait: {seconds_s: 2}\n"
    assert _errors(ok) == []
    bad = HEAD + "backend: {loopback: {port: 0}}\nsteps:\n  - wait: {seconds: 2}\n"
    got = _errors(bad)
    assert [(line, path) for line, _c, path, _m in got] == [
        (3, "backend.loopback.port"),
        (5, "steps.0.wait.seconds_s"),
        (5, "steps.0.wait.seconds"),
    ]
    assert "did you mean 'seconds_s'" in got[2][3]


def test_broken_plugins_are_validation_errors() -> None:
    text = HEAD + (
        "steps:\n  - broken_step: {}\n  - tbranch:\n      exit: main\n"
        "      detector: {broken: {}}\n"
    )
    got = _errors(text)
    assert [(line, path) for line, _c, path, _m in got] == [
        (4, "steps.0.broken_step"),
        (7, "steps.1.tbranch.detector.broken"),
    ]
    assert all("failed to load" in m for *_x, m in got)


def test_unknown_plugin_names_suggest() -> None:
    got = _errors(HEAD + "backend: {loopbak: {}}\nsteps:\n  - wiat: {}\n")
    assert "did you mean 'loopback'" in got[0][3]
    assert "did you mean 'wait'" in got[1][3]


def test_overrides_move_the_limits() -> None:
    fast = "control: {speed_mps: 0.09}\nsteps:\n  - straight: {distance_m: 1}\n"
    assert [p for _l, _c, p, _m in _errors(HEAD + fast)] == ["control.speed_mps"]
    assert _errors(HEAD + "robot_overrides: {max_speed_mps: 0.1}\n" + fast) == []


def test_trajectory_range_follows_overridden_joint_range() -> None:
    step = "steps:\n  - tbranch: {exit: main, trajectory: {alpha_deg: 35, beta_deg: 15}}\n"
    assert _errors(HEAD + step) == []
    got = _errors(HEAD + "robot_overrides: {middle_joint_max_deg: 45}\n" + step)
    assert [(p, "50°" in m) for _l, _c, p, m in got] == [("steps.0.tbranch.trajectory.alpha_deg", True)]
    got = _errors(HEAD + "robot_overrides: {middle_joint_min_deg: -10}\n" + step)
    assert "-20°" in got[0][3]


@pytest.mark.parametrize(
    ("adapt", "needle"),
    [
        ("{threshold_deg: [1.0, -0.5]}", "greater than 0"),
        ("{threshold_sigma: [4.0, 0]}", "greater than 0"),
        ("{threshold_sigma: [3.5]}", "detector 'moving_average' has no threshold_sigma parameter to adapt"),
        ("{omega_rad_s: [1.6, 3.0]}", "peak joint speed"),
        ("{backoff_m: [0.25, 0.25, 0.25, 0.25]}", "4 values for 3 attempts"),
    ],
)
def test_adaptation_lists(adapt: str, needle: str) -> None:
    text = HEAD + f"steps:\n  - tbranch: {{exit: main, retry: {{attempts: 3, adapt: {adapt}}}}}\n"
    got = _errors(text)
    assert any(needle in m for *_x, m in got), got


def test_checks_still_run_when_the_schema_fails() -> None:
    text = (
        "version: 1\nname: 5\ncontrol: {speed_mps: 0.2}\n"
        "steps:\n  - straight: {distance_m: 0.2, speed_mps: 0.3}\n  - bend: {}\n"
    )
    paths = [p for _l, _c, p, _m in _errors(text)]
    assert paths == ["name", "control.speed_mps", "steps.0.straight.speed_mps",
                     "steps.1.bend.angle_deg"]


def test_default_detector_is_checked_against_the_real_registry() -> None:
    # The built-in moving_average detector (detection/moving_average.py) with its Params model.
    text = HEAD + "steps:\n  - tbranch: {exit: main, detector: {moving_average: {min_samples: 0}}}\n"
    try:
        load_mission_text(text, "m.yaml")
    except MissionFileError as exc:
        got: list[Any] = [(e.path, e.message) for e in exc.errors]
    assert got[0][0] == "steps.0.tbranch.detector.moving_average.min_samples"


class StrictSim:
    """Registered under the built-in name ``sim``: its own Options decide what ``backend: {sim:}`` takes."""

    class Options(BaseModel):
        model_config = ConfigDict(extra="forbid")
        lane: int = Field(1, ge=1, le=4)


def test_built_in_backend_options_come_from_the_registry_class() -> None:
    # A registry whose 'sim' is another class validates 'sim' options with that class's model:
    # nothing in the mission model knows the built-in backends by name.
    regs = _registries()
    regs.backends.register("sim", StrictSim)
    text = HEAD + "backend: {sim: {lane: 2}}\nsteps:\n  - straight: {distance_m: 0.1}\n"
    loaded = load_mission_text(text, "m.yaml", registries=regs)
    assert isinstance(loaded.mission.backend.options, StrictSim.Options)
    assert loaded.mission.backend.options.lane == 2
    with pytest.raises(MissionFileError) as exc:
        load_mission_text(HEAD + "backend: {sim: {seed: 1}}\nsteps:\n  - straight: {distance_m: 0.1}\n",
                          "m.yaml", registries=regs)
    assert [(e.line, e.path) for e in exc.value.errors] == [(3, "backend.sim.seed")]


def test_built_in_and_plugin_options_are_validated_alike() -> None:
    from airo_mission.mission.backend_options import CanOptions, SimOptions

    sim = load_mission_text(HEAD + "backend: {sim: {seed: 7}}\nsteps:\n  - straight: {distance_m: 0.1}\n",
                            "m.yaml", registries=_registries())
    assert isinstance(sim.mission.backend.options, SimOptions) and sim.mission.backend.options.seed == 7
    can = load_mission_text(HEAD + "backend: {can: }\nsteps:\n  - straight: {distance_m: 0.1}\n",
                            "m.yaml", registries=_registries())
    assert isinstance(can.mission.backend.options, CanOptions)
    plugin = load_mission_text(HEAD + "backend: {loopback: {port: 9000}}\nsteps:\n  - straight: {distance_m: 0.1}\n",
                               "m.yaml", registries=_registries())
    assert isinstance(plugin.mission.backend.options, LoopbackBackend.Options)
    got = _errors(HEAD + "backend:\n  sim: {noise: {psi2_sigma_deg: -1}}\nsteps:\n  - straight: {distance_m: 0.1}\n")
    assert [(line, col, path) for line, col, path, _m in got] == [(4, 33, "backend.sim.noise.psi2_sigma_deg")]
    assert "greater than or equal to 0" in got[0][3]


def test_the_schema_lists_the_registry_backends_with_their_options_models() -> None:
    from airo_mission.mission.schema import mission_schema

    regs = Registry(BACKENDS, "backend")
    schema = mission_schema(regs)
    props = schema["$defs"]["BackendSpec"]["properties"]
    assert sorted(props) == ["can", "replay", "sim"]
    assert schema["$defs"]["SimOptions"]["properties"]["noise"]["$ref"] == "#/$defs/NoiseOptions"
    # A backend registered in code (not from this distribution) is not in the checked-in schema.
    regs.register("loopback", LoopbackBackend)
    assert "loopback" not in mission_schema(regs)["$defs"]["BackendSpec"]["properties"]
