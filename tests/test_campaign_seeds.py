"""Per-trial seeds depend on (campaign seed, mission, trial) only."""

from __future__ import annotations

import pytest

from airo_mission.campaign.seeds import MAX_SEED, check_campaign_seed, trial_seed, trial_seeds
from airo_mission.errors import ConfigError


def test_seeds_are_a_pure_function_of_their_inputs() -> None:
    assert trial_seed(7, 1, 3) == trial_seed(7, 1, 3)
    assert trial_seeds(7, 1, 5)[3] == trial_seed(7, 1, 3)
    # Asking for more trials does not change the earlier ones.
    assert trial_seeds(7, 1, 50)[:5] == trial_seeds(7, 1, 5)


def test_seeds_differ_across_missions_trials_and_campaigns() -> None:
    seeds = {trial_seed(s, m, k) for s in (0, 1) for m in range(4) for k in range(50)}
    assert len(seeds) == 2 * 4 * 50
    assert all(0 <= x < MAX_SEED for x in seeds)
    # Mission and trial are not interchangeable.
    assert trial_seed(0, 1, 2) != trial_seed(0, 2, 1)


def test_bad_campaign_seed() -> None:
    for bad in (-1, MAX_SEED, True, 1.5):
        with pytest.raises(ConfigError):
            check_campaign_seed(bad)  # type: ignore[arg-type]
    with pytest.raises(ConfigError):
        trial_seed(0, -1, 0)
