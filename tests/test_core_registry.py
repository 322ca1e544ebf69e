"""The name registries: lazy loading, did-you-mean, broken plugins disable only themselves."""

from __future__ import annotations

from pathlib import Path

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


def test_a_distribution_installed_while_the_process_runs_is_found_by_the_next_registry(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The entry-point scan is kept between registries (registry.py), but not past a change to what is installed."""
    import importlib
    import os

    def install(name: str, detector: str) -> None:
        info = tmp_path / f"{name.replace('-', '_')}-1.0.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n")
        (info / "entry_points.txt").write_text(f"[{DETECTORS}]\n{detector} = {name}_mod:Detector\n")

    assert "scan_probe_one" not in Registry(DETECTORS, "detector")
    install("scan-probe-one", "scan_probe_one")
    monkeypatch.syspath_prepend(str(tmp_path))  # a new sys.path entry
    importlib.invalidate_caches()
    assert Registry(DETECTORS, "detector").provider("scan_probe_one") == "scan-probe-one"
    install("scan-probe-two", "scan_probe_two")  # a new distribution in a folder already on sys.path
    # as a later install would: the folder's time moves on (importlib.metadata keys its listings on it too;
    # two changes within one filesystem timestamp tick would look like one to both)
    st = os.stat(tmp_path)
    os.utime(tmp_path, ns=(st.st_atime_ns, st.st_mtime_ns + 10_000_000))
    importlib.invalidate_caches()
    found = Registry(DETECTORS, "detector")
    assert "scan_probe_one" in found and "scan_probe_two" in found
