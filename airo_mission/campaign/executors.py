"""Where trials run: this process, local worker processes, or a Dask cluster.

Every executor takes a picklable module-level function and a list of tasks
and returns the results in task order, whatever order they finished in, so
the numbers of a campaign never depend on the executor. ``on_done(task,
result)`` is called in the calling process as each task finishes (the
progress bar). Dask is an optional extra (``pip install
'airo-mission[dask]'``) and is imported only when asked for.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import multiprocessing as mp
import os
import signal
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from airo_mission.errors import BackendError, ConfigError

__all__ = [
    "Executor",
    "InlineExecutor",
    "ProcessExecutor",
    "DaskExecutor",
    "make_executor",
    "default_jobs",
    "cap_jobs",
    "MAX_JOBS",
]

#: Most worker processes even with ``--jobs-force`` (a typo guard against forking thousands).
MAX_JOBS = 256

T = TypeVar("T")
R = TypeVar("R")
OnDone = Callable[[Any, Any], None]


def default_jobs() -> int:
    """The CPU count this process may use (affinity-aware where the OS tells)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def cap_jobs(jobs: int | None, force: bool = False) -> tuple[int | None, str | None]:
    """``--jobs`` capped at the CPU count unless ``force``; returns the count and a note when capped.

    More processes than CPUs only share the same cores (each trial is pure
    Python, CPU-bound) and cost memory; ``--jobs 999`` on 2 cores is a typo.
    """
    if jobs is None:
        return None, None
    if jobs < 1:
        raise ConfigError(f"--jobs must be at least 1, got {jobs}")
    if jobs > MAX_JOBS:
        raise ConfigError(f"--jobs must be at most {MAX_JOBS}, got {jobs}")
    cpus = default_jobs()
    if jobs <= cpus or force:
        return jobs, None
    return cpus, f"--jobs {jobs} capped at {cpus}, the CPUs this process may use (--jobs-force runs {jobs})"


def _worker_init() -> None:
    """In each worker: Ctrl-C is the parent's to handle, SIGTERM ends the worker, and so does the parent's death.

    The parent stops the workers itself on SIGINT/SIGTERM; a worker that also
    got the terminal's SIGINT would print its own traceback. A fork inherits
    the parent's handlers, hence the reset. ``PR_SET_PDEATHSIG`` (Linux) sends
    SIGTERM when the parent dies, SIGKILL included, so no worker is orphaned.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG = 1
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass


class Executor(ABC):
    """Runs ``fn`` over tasks; a context manager so workers are always shut down."""

    #: How many tasks can run at once (used to size task batches).
    workers: int = 1

    @abstractmethod
    def map(self, fn: Callable[[T], R], tasks: Sequence[T], on_done: OnDone | None = None) -> list[R]:
        """``[fn(t) for t in tasks]``, possibly in parallel, in task order."""

    def describe(self) -> str:
        return type(self).__name__

    def close(self) -> None:  # noqa: B027 - optional hook, nothing to release by default
        """Release workers; idempotent."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class InlineExecutor(Executor):
    """One job: trials run in this process, one after the other (no pickling)."""

    workers = 1

    def map(self, fn: Callable[[T], R], tasks: Sequence[T], on_done: OnDone | None = None) -> list[R]:
        out: list[R] = []
        for task in tasks:
            result = fn(task)
            out.append(result)
            if on_done:
                on_done(task, result)
        return out

    def describe(self) -> str:
        return "local:1"


def _call_indexed(job: tuple[Callable[[Any], Any], int, Any]) -> tuple[int, Any]:
    """In a worker: ``(i, fn(task))``, so results can be put back in task order."""
    fn, i, task = job
    return i, fn(task)


class ProcessExecutor(Executor):
    """``jobs`` local worker processes (``multiprocessing.Pool``, whose ``terminate()`` stops them at once).

    An interruption (Ctrl-C, the command's SIGTERM handler) or an error
    terminates the workers before it propagates: no worker outlives the
    campaign, and none keeps running trials nobody will read.
    """

    def __init__(self, jobs: int) -> None:
        if jobs < 1:
            raise ConfigError(f"--jobs must be at least 1, got {jobs}")
        self.workers = jobs
        self._pool: Any = None

    def map(self, fn: Callable[[T], R], tasks: Sequence[T], on_done: OnDone | None = None) -> list[R]:
        if self._pool is None:
            self._pool = mp.get_context().Pool(self.workers, initializer=_worker_init)
        out: list[Any] = [None] * len(tasks)
        try:
            jobs = [(fn, i, task) for i, task in enumerate(tasks)]
            for i, result in self._pool.imap_unordered(_call_indexed, jobs):
                out[i] = result
                if on_done:
                    on_done(tasks[i], result)
        except BaseException:
            self.terminate()
            raise
        return out

    def terminate(self) -> None:
        """Stop every worker now (SIGTERM) and wait for them: idempotent."""
        pool, self._pool = self._pool, None
        if pool is not None:
            pool.terminate()
            pool.join()

    def describe(self) -> str:
        return f"local:{self.workers}"

    def close(self) -> None:
        pool, self._pool = self._pool, None
        if pool is not None:
            pool.close()
            pool.join()


def _import_distributed() -> Any:
    try:
        import distributed
    except ImportError:
        raise ConfigError(
            "Dask is not installed: install the extra with "
            "\"pip install 'airo-mission[dask]'\" to use --scheduler or --dask-local"
        ) from None
    return distributed


class DaskExecutor(Executor):
    """A Dask distributed cluster: an existing scheduler, or a local one on loopback.

    A local cluster uses worker processes with one thread each (the simulator
    is pure Python and holds the GIL) and listens on 127.0.0.1 only, without
    a dashboard, so nothing is exposed beyond this machine.
    """

    def __init__(self, scheduler: str | None = None, *, local_workers: int | None = None) -> None:
        if (scheduler is None) == (local_workers is None):
            raise ConfigError("give either a scheduler address or a local worker count")
        distributed = _import_distributed()
        self._cluster: Any = None
        try:
            if scheduler is not None:
                self._client = distributed.Client(scheduler, timeout="10s")
                self.workers = max(1, sum(self._client.nthreads().values()))
                self._where = scheduler
            else:
                assert local_workers is not None
                self._cluster = distributed.LocalCluster(
                    n_workers=local_workers,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=None,
                    silence_logs=40,  # logging.ERROR: keep stderr for the progress bar
                )
                self._client = distributed.Client(self._cluster)
                self.workers = local_workers
                self._where = f"dask-local:{local_workers}"
        except (OSError, TimeoutError) as exc:
            self.close()
            raise BackendError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None

    def map(self, fn: Callable[[T], R], tasks: Sequence[T], on_done: OnDone | None = None) -> list[R]:
        distributed = _import_distributed()
        futures = self._client.map(fn, list(tasks), pure=False)
        index = {fut.key: i for i, fut in enumerate(futures)}
        out: list[Any] = [None] * len(tasks)
        try:
            for fut in distributed.as_completed(futures):
                i = index[fut.key]
                out[i] = fut.result()
                if on_done:
                    on_done(tasks[i], out[i])
        except BaseException:
            self._client.cancel(futures)
            raise
        return out

    def describe(self) -> str:
        return self._where

    def close(self) -> None:
        client = getattr(self, "_client", None)
        if client is not None:
            client.close()
            self._client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


def make_executor(
    jobs: int | None = None, scheduler: str | None = None, dask_local: bool = False
) -> Executor:
    """The executor the command line asked for: ``--jobs``, ``--scheduler`` or ``--dask-local``."""
    if scheduler is not None and dask_local:
        raise ConfigError("--scheduler and --dask-local exclude each other")
    if jobs is not None and jobs < 1:
        raise ConfigError(f"--jobs must be at least 1, got {jobs}")
    if scheduler is not None:
        if not scheduler.strip():
            raise ConfigError("--scheduler needs an address like tcp://HOST:PORT")
        return DaskExecutor(scheduler)
    n = jobs if jobs is not None else default_jobs()
    if dask_local:
        return DaskExecutor(local_workers=n)
    return InlineExecutor() if n == 1 else ProcessExecutor(n)
