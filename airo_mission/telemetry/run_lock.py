"""Claiming a run directory: one process writes it, atomically chosen, and holds it while it runs.

Two runs given the same ``--out`` at the same moment used to pass the
"empty directory" check together and write into one directory. A claim closes
that race with an OS lock: ``flock(LOCK_EX | LOCK_NB)`` on the run directory
itself (its own file descriptor, opened ``O_DIRECTORY``), held for the life of
the writing process. Locking the directory rather than a lock file inside it
keeps the directory's contents exactly the run's files (nothing for a reader,
a resume's set-aside or a test to skip) and leaves nothing behind when a
loser gives up. The kernel drops the lock when the process dies, SIGKILL
included, so a crashed run never leaves a stale lock.

A claim is: create the directory (or take an existing empty one), take the
lock, check that the path still names the directory that was locked (a
loser may have removed an empty one meanwhile), then check emptiness under
the lock. Of N processes racing for one path exactly one wins; the others
get a :class:`ConfigError` (exit 2) and write nothing. A claim that created
its directory (and its parents, ``runs/``) and leaves them empty (the run
was refused before its first file) removes them on release, so a
configuration error leaves no run directory behind.

API (the engine's session ports these three calls):

* :func:`claim_run_dir` ``(out_dir, mission_name, runs_root) -> RunDirClaim``
  for a new run (``--out`` or the default ``runs/<name>-<UTC>``);
* :func:`claim_existing` ``(path)`` for ``--resume`` and ``summarize``: the
  directory must exist and no other process may hold it;
* :func:`ensure_not_live` ``(path)`` for readers (``plot``, ``report``): refuse
  while a process holds the directory, without taking it.

A :class:`RunDirClaim` has ``.path`` and ``.release()`` (idempotent) and is a
context manager. Not covered: file systems where ``flock`` is not shared
between hosts (some NFS set-ups) — two machines writing one network
directory are not detected. A child made by ``fork`` without ``exec``
inherits the lock (the descriptor is close-on-exec only).
"""

from __future__ import annotations

import errno
import fcntl
import os
from pathlib import Path
from types import TracebackType

from airo_mission.errors import ConfigError
from airo_mission.telemetry.run_dir import default_run_dir

__all__ = ["RunDirClaim", "claim_run_dir", "claim_existing", "ensure_not_live", "is_live", "LIVE_MESSAGE"]

#: How a directory held by another process is described in every refusal.
LIVE_MESSAGE = "a run in another process is writing it (the directory is locked); wait for that run to end"

_RETRIES = 16  # a path removed and re-created under us this often is being fought over: give up


class RunDirClaim:
    """A run directory held by this process until :meth:`release` (or the end of a ``with``)."""

    def __init__(self, path: Path, fd: int, *, made: tuple[Path, ...] = ()) -> None:
        self.path = path
        self._fd: int | None = fd
        self._made = made  # directories this claim created, the run directory first

    @property
    def held(self) -> bool:
        return self._fd is not None

    def release(self) -> None:
        """Drop the lock (idempotent); remove the directories this claim made while they are still empty."""
        fd, self._fd = self._fd, None
        if fd is None:
            return
        try:
            for made in self._made:
                try:
                    made.rmdir()  # only succeeds when empty: never removes a run's (or another run's) files
                except OSError:
                    break
        finally:
            try:
                fcntl.flock(fd, fcntl.LOCK_UN)  # also for a forked child still holding the descriptor
            except OSError:
                pass
            os.close(fd)  # closing the last descriptor drops the flock

    def __enter__(self) -> RunDirClaim:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.release()

    def __repr__(self) -> str:
        return f"RunDirClaim({str(self.path)!r}, held={self.held})"


def _os_error(option: str, path: Path, exc: OSError) -> ConfigError:
    return ConfigError(f"{option} {path}: {exc.strerror or exc}")


def _open_dir(path: Path) -> int:
    return os.open(path, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)


def _try_lock(fd: int, kind: int) -> bool:
    try:
        fcntl.flock(fd, kind | fcntl.LOCK_NB)
    except OSError as exc:
        if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
            return False
        raise
    return True


def _same_dir(fd: int, path: Path) -> bool:
    """The path still names the directory behind ``fd`` (not removed, not replaced)."""
    try:
        now = os.stat(path)
    except FileNotFoundError:
        return False
    held = os.fstat(fd)
    return (now.st_dev, now.st_ino) == (held.st_dev, held.st_ino)


def _make_missing(path: Path, option: str) -> list[Path]:
    """Create ``path`` and its missing parents; return the ones this call made (removed again on release)."""
    missing, p = [], path
    while not p.exists() and p != p.parent:
        missing.append(p)
        p = p.parent
    try:
        path.mkdir(parents=True)
    except FileExistsError:
        return []
    except OSError as exc:
        raise _os_error(option, path, exc) from None
    return missing


def _lock_once(path: Path, option: str, *, must_exist: bool, made: list[Path]) -> RunDirClaim | None:
    """One attempt at opening and locking ``path``; None when it vanished or was replaced meanwhile."""
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{option} {path}: exists and is not a directory")
    try:
        fd = _open_dir(path)
    except FileNotFoundError:
        if must_exist:
            raise ConfigError(f"{option} {path}: no such directory") from None
        return None  # removed between mkdir and open: try again
    except OSError as exc:
        raise _os_error(option, path, exc) from None
    try:
        if not _try_lock(fd, fcntl.LOCK_EX):
            raise ConfigError(f"{option} {path}: {LIVE_MESSAGE}")
        if not _same_dir(fd, path):
            os.close(fd)
            return None  # we locked a directory that is gone: claim the new one
        return RunDirClaim(path, fd, made=tuple(made))
    except BaseException:
        os.close(fd)
        raise


def _require_empty(claim: RunDirClaim, path: Path, option: str) -> None:
    """A new run never writes into a directory that already holds files (another run's records)."""
    try:
        non_empty = any(path.iterdir())
    except OSError as exc:
        claim.release()
        raise _os_error(option, path, exc) from None
    if non_empty:
        claim.release()
        raise ConfigError(f"{option} {path}: directory exists and is not empty; choose a new one")


def _claim(path: Path, option: str, *, must_exist: bool) -> RunDirClaim:
    for _ in range(_RETRIES):
        made = [] if must_exist else _make_missing(path, option)
        claim = _lock_once(path, option, must_exist=must_exist, made=made)
        if claim is None:
            continue
        if not must_exist:
            _require_empty(claim, path, option)
        return claim
    raise ConfigError(f"{option} {path}: the directory keeps being removed and re-created; choose a new one")


def claim_run_dir(out_dir: Path | None, mission_name: str, runs_root: Path = Path("runs"), *,
                  option: str = "--out") -> RunDirClaim:
    """Claim the directory of a new run (see the module docstring); ConfigError (exit 2) when refused.

    Without ``out_dir`` the default ``runs_root/<name>-<UTC>`` is used; a
    default name another process has just taken moves on to the next free
    one instead of failing, since nobody asked for that exact name.
    """
    if out_dir is not None:
        return _claim(Path(out_dir), option, must_exist=False)
    for _ in range(_RETRIES):
        path = default_run_dir(mission_name, Path(runs_root))
        try:
            return _claim(path, option, must_exist=False)
        except ConfigError:
            if path.exists():
                continue  # taken by a concurrent run in the same second: the next free name
            raise
    raise ConfigError(f"cannot find a free run directory under {runs_root}; give --out DIR")


def claim_existing(path: Path, *, option: str = "--resume") -> RunDirClaim:
    """Claim an existing run directory (resume, summarize): refused while another process holds it."""
    return _claim(Path(path), option, must_exist=True)


def is_live(path: Path) -> bool:
    """True while another process (or another claim in this one) holds the run directory."""
    try:
        fd = _open_dir(Path(path))
    except OSError:
        return False  # not a directory: the caller's own checks say what is wrong
    try:
        return not _try_lock(fd, fcntl.LOCK_SH)
    finally:
        os.close(fd)


def ensure_not_live(path: Path, *, what: str = "") -> None:
    """ConfigError (exit 2) when a run is still writing ``path``: a reader would see a half-written run."""
    if is_live(path):
        prefix = f"{what} " if what else ""
        raise ConfigError(f"{prefix}{path}: {LIVE_MESSAGE}")
