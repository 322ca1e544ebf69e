"""The search: Optuna's TPE sampler proposes T-branch settings, campaigns score them, the best is kept.

Candidates are evaluated one after the other (each campaign spreads its
trials over the executor's workers), so the sampler sees the same history in
the same order on every run: with the same ``--seed`` the same candidates
come out, whatever ``--jobs`` or executor. Candidate 0 is the mission as
written, scored on the same seeds, so the tuner reports what it gained and
never returns something worse than the input. The budget is checked before
each candidate: a candidate is started only if the time the last one took
(twice, with the confirmation run) still fits.
"""

from __future__ import annotations

import math
import time
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from airo_mission.campaign.executors import Executor
from airo_mission.campaign.seeds import MAX_SEED
from airo_mission.engine.signals import StopRequest
from airo_mission.errors import ConfigError, MissionFileError
from airo_mission.mission.loader import LoadedMission, load_mission_text
from airo_mission.tune.objective import DEFAULT_MIN_SUCCESS, Score, evaluate, rank_key
from airo_mission.tune.space import (
    Dimension,
    Limits,
    Suggest,
    active_dimensions,
    limits_of,
    suggest_setting,
)
from airo_mission.tune.writer import (
    Change,
    effective_value,
    tbranch_steps,
    tuned_text,
    turning_steps,
)

__all__ = [
    "Candidate", "TuneResult", "run_tuning", "baseline_setting", "candidate_mission", "InvalidCandidate",
    "check_tunable",
]


@dataclass(frozen=True)
class Candidate:
    """One evaluated setting: number 0 is the mission as written."""

    number: int
    setting: dict[str, Any]
    score: Score
    changes: tuple[Change, ...]
    wall_s: float
    error: str | None = None  # why the setting was not a valid mission (then the score is empty)


@dataclass
class TuneResult:
    """Everything the command writes and prints."""

    mission: LoadedMission
    dims: tuple[Dimension, ...]
    limits: Limits
    trials: int
    seed: int
    min_success: float
    candidates: list[Candidate] = field(default_factory=list)
    stopped_by: str = "n_candidates"  # or "budget", "interrupted"
    wall_s: float = 0.0
    confirmation: Score | None = None  # the best on fresh seeds (campaign seed + 1)
    confirmation_seed: int | None = None

    @property
    def best(self) -> Candidate | None:
        valid = [c for c in self.candidates if c.error is None]
        if not valid:
            return None
        return min(valid, key=lambda c: rank_key(c.score, self.min_success, c.number))

    @property
    def baseline(self) -> Candidate | None:
        return next((c for c in self.candidates if c.number == 0), None)


def baseline_setting(loaded: LoadedMission, dims: tuple[Dimension, ...]) -> dict[str, Any]:
    """The current values of the searched settings (its detector's threshold only) of the first branch turn.

    A tee passed straight (the first T-branch steps of a long main) does not use
    them: the first step that turns is the one whose values say what the tuner starts from.
    """
    _, params = (turning_steps(loaded) or tbranch_steps(loaded))[0]
    detector = next(iter(params.detector))
    setting: dict[str, Any] = {}
    for dim in dims:
        if dim.detector is not None and dim.detector != detector:
            continue
        if dim.only_detectors is not None and detector not in dim.only_detectors:
            continue
        value = effective_value(loaded, params, dim.name)
        if value is not None:
            setting[dim.name] = value
    return setting


def check_tunable(loaded: LoadedMission, name: str) -> None:
    """A one-line error unless the mission has a T-branch step that turns: the settings tune searches are a turn's."""
    if not tbranch_steps(loaded):
        raise ConfigError(f"{name}: the mission has no tbranch step; tune searches T-branch settings")
    if not turning_steps(loaded):
        raise ConfigError(f"{name}: every tbranch step of the mission passes its tee straight along the main line; "
                          "tune searches the settings of a turn into or out of a branch")


def candidate_mission(
    loaded: LoadedMission, setting: Mapping[str, Any], dims: tuple[Dimension, ...]
) -> tuple[LoadedMission, list[Change]]:
    """The mission with ``setting`` applied, loaded from its text exactly as the tuned file would be."""
    text, changes, _ = tuned_text(loaded, setting, dims)
    try:
        return load_mission_text(text, loaded.path, Path(loaded.path).parent), changes
    except MissionFileError as exc:
        first = exc.errors[0].format() if exc.errors else str(exc)
        raise InvalidCandidate(f"not a valid mission: {first}") from None


class InvalidCandidate(ConfigError):
    """A candidate setting the mission model rejects."""


def _sampler_seed(seed: int) -> int:
    """A 32-bit seed for Optuna's sampler (numpy's legacy generator) from the 63-bit campaign seed."""
    return int(np.random.SeedSequence(seed).generate_state(1, dtype=np.uint32)[0])


def _optuna_suggest(trial: Any) -> Suggest:
    def suggest(name: str, kind: str, low: float, high: float, step: float | None, choices: tuple[str, ...]) -> Any:
        if kind == "choice":
            return trial.suggest_categorical(name, list(choices))
        if kind == "log":
            return trial.suggest_float(name, low, high, log=True)
        if step is not None:  # Optuna wants high on the grid of low + k·step
            high = round(low + math.floor((high - low) / step + 1e-9) * step, 10)
        return trial.suggest_float(name, low, high, step=step)

    return suggest


def _import_optuna() -> Any:
    try:
        import optuna
    except ImportError:
        raise ConfigError("tune needs its extra: install it with \"pip install 'airo-mission[tune]'\"") from None
    return optuna


def run_tuning(
    loaded: LoadedMission,
    *,
    n_candidates: int,
    trials: int,
    seed: int,
    executor: Executor,
    budget_s: float | None = None,
    min_success: float = DEFAULT_MIN_SUCCESS,
    stop: StopRequest | None = None,
    confirm: bool = True,
    dims: tuple[Dimension, ...] | None = None,
    on_candidate: Callable[[Candidate, TuneResult], None] | None = None,
    clock: Callable[[], float] = time.monotonic,
) -> TuneResult:
    """Search ``n_candidates`` settings (plus the mission as written) within ``budget_s``.

    Ctrl-C (a KeyboardInterrupt) ends the search: the candidate being
    evaluated is dropped, the finished ones are kept, ``stopped_by`` is
    ``"interrupted"``. ``clock`` is injected for the budget's tests.
    """
    check_tunable(loaded, loaded.path)
    optuna = _import_optuna()
    dims = dims if dims is not None else active_dimensions()
    limits = limits_of(loaded)
    result = TuneResult(loaded, dims, limits, trials, seed, min_success)
    started = clock()
    last_s = 0.0

    def fits() -> bool:
        if budget_s is None:
            return True
        spare = 2.0 if confirm else 1.0
        return clock() - started + spare * last_s <= budget_s

    def run(number: int, setting: dict[str, Any]) -> Score:
        nonlocal last_s
        t0 = clock()
        error = None
        try:
            mission, changes = candidate_mission(loaded, setting, dims) if number else (loaded, [])
            score = evaluate(mission, trials=trials, seed=seed, executor=executor, stop=stop)
        except InvalidCandidate as exc:
            # a combination the mission model refuses (a rule between two searched fields that the
            # space does not know): scored as a failure, so the sampler moves away from it
            error, changes, score = str(exc), [], Score(0, 0, 0, 0, None, None, None)
        last_s = clock() - t0
        candidate = Candidate(number, dict(setting), score, tuple(changes), last_s, error)
        result.candidates.append(candidate)
        if on_candidate is not None:
            on_candidate(candidate, result)
        return score

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        sampler = optuna.samplers.TPESampler(
            seed=_sampler_seed(seed),
            multivariate=True,
            group=True,  # the threshold is a different parameter per detector: a conditional space
            n_startup_trials=max(1, min(10, n_candidates // 3)),
        )
    study = optuna.create_study(direction="maximize", sampler=sampler)
    try:
        run(0, baseline_setting(loaded, dims))
        for number in range(1, n_candidates + 1):
            if not fits():
                result.stopped_by = "budget"
                break
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                trial = study.ask()
                setting = suggest_setting(_optuna_suggest(trial), limits, dims)
            score = run(number, setting)
            # Optuna's constraint (≤ 0 is feasible), which its TPE sampler reads from the trial (Optuna ≥ 5)
            trial.set_constraint("mission_success", min_success - score.mission_success_rate)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                study.tell(trial, score.first_attempt_rate)
        best = result.best
        if confirm and best is not None:
            result.confirmation_seed = (seed + 1) % MAX_SEED
            mission = candidate_mission(loaded, best.setting, dims)[0] if best.number else loaded
            result.confirmation = evaluate(
                mission, trials=trials, seed=result.confirmation_seed, executor=executor, stop=stop
            )
    except KeyboardInterrupt:
        result.stopped_by = "interrupted"
    result.wall_s = clock() - started
    return result
