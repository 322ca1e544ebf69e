"""``plugins:`` names installed plugin distributions and covers every plugin name a mission uses."""

from __future__ import annotations

from pathlib import Path

import pytest

from airo_mission.mission.checks import default_registries
from airo_mission.mission.loader import check_file

EXAMPLE = "airo-detector-example"
MISSION = """\
version: 1
name: plugin-check
{plugins}pipe: courses/A
steps:
  - straight: {{distance_m: 0.25}}
  - tbranch:
      exit: main
      detector: {{{detector}: {{threshold_deg: 0.8}}}}
  - straight: {{distance_m: 0.3}}
"""


def _errors(tmp_path: Path, plugins: str, detector: str = "consecutive") -> list[tuple[int, int, str, str]]:
    path = tmp_path / "m.yaml"
    path.write_text(MISSION.format(plugins=plugins, detector=detector))
    return [(e.line, e.column, e.path, e.message) for e in check_file(path)]


@pytest.fixture
def example_plugin() -> None:
    regs = default_registries()
    if regs.detectors.provider("consecutive") != EXAMPLE:
        pytest.skip(f"{EXAMPLE} is not installed (pip install -e plugins/{EXAMPLE})")


def test_a_plugin_detector_needs_its_distribution_listed(tmp_path: Path, example_plugin: None) -> None:
    errors = _errors(tmp_path, "")
    assert len(errors) == 1
    line, col, path, message = errors[0]
    assert (line, path) == (8, "steps.1.tbranch.detector.consecutive")
    assert f"comes from plugin '{EXAMPLE}'; add it to plugins:" in message


@pytest.mark.parametrize("spelling", [EXAMPLE, "airo_detector_example", "Airo.Detector-Example"])
def test_a_listed_plugin_is_accepted_as_pip_spells_it(tmp_path: Path, example_plugin: None, spelling: str) -> None:
    assert _errors(tmp_path, f"plugins: [{spelling}]\n") == []


def test_an_unknown_plugin_is_an_error_at_its_item_with_a_suggestion(tmp_path: Path, example_plugin: None) -> None:
    errors = _errors(tmp_path, f"plugins: [{EXAMPLE}, airo-detector-exampel]\n")
    assert [(e[0], e[1], e[2]) for e in errors] == [(3, 34, "plugins.1")]
    assert f"did you mean '{EXAMPLE}'" in errors[0][3]


def test_built_in_names_need_no_plugins_and_the_framework_is_not_one(tmp_path: Path) -> None:
    assert _errors(tmp_path, "", detector="moving_average") == []
    errors = _errors(tmp_path, "plugins: [airo-mission]\n", detector="moving_average")
    assert [e[2] for e in errors] == ["plugins.0"] and "itself, not a plugin" in errors[0][3]
