"""The pipe as built is not its map (issue 28 item 4): backend.sim.as_built, swept by campaigns."""

from __future__ import annotations

import dataclasses

import pytest

from airo_mission.backends.sim.as_built import true_straight_lengths
from airo_mission.backends.sim.options import AsBuiltError, FeatureOffset
from airo_mission.campaign.sweep import apply_parameter, parse_sweep
from airo_mission.engine.session import execute
from airo_mission.errors import BackendError
from airo_mission.mission.loader import load_mission
from airo_mission.mission.pipe import PipeNetwork

PIPE = PipeNetwork.model_validate({
    "version": 1, "name": "t", "inner_diameter_m": 0.104,
    "segments": [
        {"straight": {"length_m": 2.0}},
        {"tee": {"entry": "main", "exit": "main"}},
        {"straight": {"length_m": 3.0}},
        {"tee": {"entry": "main", "exit": "branch"}},
        {"straight": {"length_m": 1.0}},
    ],
})


def test_the_default_is_the_map() -> None:
    assert true_straight_lengths(PIPE, AsBuiltError()) == {0: 2.0, 2: 3.0, 4: 1.0}


def test_offset_scale_and_one_feature() -> None:
    err = AsBuiltError(offset_m=0.1, scale=1.02, features=[FeatureOffset(segment=3, offset_m=-0.2)])
    got = true_straight_lengths(PIPE, err)
    assert got[0] == pytest.approx(2.0 * 1.02 + 0.1)
    # tee 3 alone 20 cm earlier: the straight before it shorter, the one after longer
    assert got[2] == pytest.approx(3.0 * 1.02 - 0.2)
    assert got[4] == pytest.approx(1.0 * 1.02 + 0.2)


@pytest.mark.parametrize(("err", "words"), [
    (AsBuiltError(features=[FeatureOffset(segment=2, offset_m=0.1)]), "segment 2 is not a bend or tee"),
    (AsBuiltError(features=[FeatureOffset(segment=9, offset_m=0.1)]), "segment 9 is not a bend or tee"),
    (AsBuiltError(offset_m=-2.5), "straight segment 0 -0.500 m long"),
])
def test_impossible_errors_are_refused_in_one_line(err: AsBuiltError, words: str) -> None:
    with pytest.raises(BackendError, match=words):
        true_straight_lengths(PIPE, err)


def _course_d():
    from pathlib import Path

    return load_mission(Path(__file__).resolve().parent.parent / "missions" / "course-D.yaml")


def test_a_later_tee_is_met_later_by_the_robot_not_by_the_map() -> None:
    """On course D the true edge 10 cm later than mapped: the contact is lost ~10 cm further along."""
    base = _course_d()
    late = apply_parameter(base, "as_built_offset_m", 0.1)
    assert late.mission.backend.options.as_built.offset_m == 0.1
    assert base.pipe == late.pipe  # the engine's map is unchanged
    lost = []
    for loaded in (base, late):
        gt = execute(loaded, backend_name="sim", seed=3, record=False).ground_truth or {}
        lost.append(gt["contact_losses"][0]["distance_m"])
    assert lost[1] - lost[0] == pytest.approx(0.1, abs=0.01)


def test_campaign_sweep_names() -> None:
    sweep = parse_sweep("as_built_offset_m=-0.1,0,0.1")
    assert sweep.kind == "as_built" and sweep.values == (-0.1, 0.0, 0.1)
    scaled = apply_parameter(_course_d(), "as_built_scale", 1.05)
    assert scaled.mission.backend.options.as_built.scale == 1.05
    assert dataclasses.is_dataclass(scaled)


def test_validate_refuses_an_error_the_pipe_cannot_take() -> None:
    """The check is at load time (validate), at the option's line, not a fault when the backend opens."""
    from pathlib import Path

    from airo_mission.errors import MissionFileError
    from airo_mission.mission.loader import load_mission_text

    text = (Path(__file__).resolve().parent.parent / "missions" / "course-D.yaml").read_text(encoding="utf-8")
    bad = text.replace("  sim: {seed: 4}", "  sim: {seed: 4, as_built: {offset_m: -0.6}}")
    assert bad != text
    with pytest.raises(MissionFileError) as info:
        load_mission_text(bad, "bad.yaml")
    (item,) = [e for e in info.value.errors if e.path == "backend.sim.as_built"]
    assert item.line == 10 and "straight segment 0" in item.message
    ok = text.replace("  sim: {seed: 4}", "  sim: {seed: 4, as_built: {offset_m: -0.1}}")
    assert load_mission_text(ok, "ok.yaml").mission.backend.options.as_built.offset_m == -0.1
