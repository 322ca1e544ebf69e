"""Executors return results in task order and report each finished task once."""

from __future__ import annotations

import math

import pytest

from airo_mission.campaign.executors import (
    InlineExecutor,
    ProcessExecutor,
    default_jobs,
    make_executor,
)
from airo_mission.errors import ConfigError

TASKS = list(range(40, 0, -1))  # big tasks first, so completion order differs from task order


def _check(executor) -> None:
    done: list[int] = []
    with executor:
        out = executor.map(math.factorial, TASKS, lambda task, res: done.append(task))
    assert out == [math.factorial(t) for t in TASKS]
    assert sorted(done) == sorted(TASKS)


def test_inline_and_process_executors_keep_order() -> None:
    _check(InlineExecutor())
    _check(ProcessExecutor(2))


def test_make_executor_choices() -> None:
    assert isinstance(make_executor(1), InlineExecutor)
    assert make_executor(2).describe() == "local:2"
    assert make_executor().workers == default_jobs()
    with pytest.raises(ConfigError):
        make_executor(0)
    with pytest.raises(ConfigError, match="exclude"):
        make_executor(scheduler="tcp://127.0.0.1:1", dask_local=True)


def test_dask_local_executor_keeps_order() -> None:
    pytest.importorskip("distributed")
    _check(make_executor(2, dask_local=True))


def test_dask_scheduler_address_executor_keeps_order() -> None:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=True, host="127.0.0.1", dashboard_address=None
    ) as cluster:
        executor = make_executor(scheduler=cluster.scheduler_address)
        assert executor.workers == 2 and executor.describe() == cluster.scheduler_address
        _check(executor)
