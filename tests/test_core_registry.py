"""The name registries: lazy loading, did-you-mean, broken plugins disable only themselves."""

from __future__ import annotations

import pytest

from airo_mission.errors import UnknownNameError
from airo_mission.registry import BACKENDS, DETECTORS, STEPS, PluginLoadError, Registry


def test_builtins_are_found_through_entry_points() -> None:
    assert {"sim", "can", "replay"} <= set(Registry(BACKENDS, "backend").names())
    assert {"straight", "bend", "tbranch", "inspect", "return"} <= set(Registry(STEPS, "step").names())
    assert "moving_average" in Registry(DETECTORS, "detector").names()


def test_unknown_name_suggests_the_closest() -> None:
    reg = Registry(BACKENDS, "backend")
    with pytest.raises(UnknownNameError, match="did you mean 'sim'"):
        reg.get("simm")


def test_broken_plugin_disables_only_itself() -> None:
    reg = Registry(
        "airo_mission.tests.none",
        "detector",
        {"good": "airo_mission.names:suggest", "bad": "airo_mission.no_such_module:Thing"},
    )
    with pytest.raises(PluginLoadError, match="failed to load"):
        reg.get("bad")
    assert reg.get("good")("sim", ["sim"]) == " (did you mean 'sim'?)"
    assert list(reg.available()) == ["good"]
    # a second lookup reports the same error without importing again
    with pytest.raises(PluginLoadError):
        reg.get("bad")


def test_registries_are_instances_not_globals() -> None:
    a = Registry("airo_mission.tests.none", "step")
    b = Registry("airo_mission.tests.none", "step")
    a.register("x", object())
    assert "x" in a and "x" not in b
