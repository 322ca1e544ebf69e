"""Per-trial seeds: trial k of mission m depends on the campaign seed, m and k only.

A seed never depends on which worker runs the trial, how many jobs there are
or in which order trials finish, so a campaign gives identical numbers on one
core, on all cores or on a Dask cluster. numpy's ``SeedSequence`` with a
spawn key ``(m, k)`` gives statistically independent streams for every pair.
Sweep points reuse the same seeds (common random numbers): the difference
between two sweep values then comes from the parameter, not from the draws.
"""

from __future__ import annotations

import numpy as np

from airo_mission.errors import ConfigError

__all__ = ["MAX_SEED", "trial_seed", "trial_seeds", "check_campaign_seed"]

#: Exclusive upper bound of a simulator seed (``SimOptions.seed``).
MAX_SEED = 2**63


def check_campaign_seed(seed: int) -> int:
    """``seed`` if it is a usable campaign seed, else a :class:`ConfigError`."""
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed < MAX_SEED:
        raise ConfigError(f"--seed expects an integer in [0, 2**63), got {seed!r}")
    return seed


def trial_seed(campaign_seed: int, mission_index: int, trial_index: int) -> int:
    """The simulator seed of trial ``trial_index`` of mission ``mission_index``."""
    check_campaign_seed(campaign_seed)
    if mission_index < 0 or trial_index < 0:
        raise ConfigError("mission and trial indices are non-negative")
    seq = np.random.SeedSequence(campaign_seed, spawn_key=(mission_index, trial_index))
    # 63 bits: the simulator's seed field is bounded below 2**63.
    return int(seq.generate_state(1, dtype=np.uint64)[0]) & (MAX_SEED - 1)


def trial_seeds(campaign_seed: int, mission_index: int, trials: int) -> list[int]:
    """Seeds of trials ``0 .. trials-1`` of one mission, in trial order."""
    return [trial_seed(campaign_seed, mission_index, k) for k in range(trials)]
