"""Writing an output file: the path it says, or one line saying why not.

``plot -o``, ``report -o`` and the observations table all go through
:func:`check_output` and :func:`write_atomic`: a directory, a name without
the expected extension or a missing parent directory is refused before any
work; the data goes to a temporary file beside the target, is flushed to
disk, then renamed over it, so a full disk or a killed process never leaves
half a file under the promised name. A character device (``/dev/full``,
``/dev/null``) cannot be renamed over, so it is written directly and its
errors reported the same way.
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path

from airo_mission.errors import ConfigError

__all__ = ["check_output", "write_atomic"]


def check_output(path: Path, extensions: tuple[str, ...], what: str = "-o") -> Path:
    """``path`` if it can name an output file of one of ``extensions`` (lower case, with the dot)."""
    path = Path(path)
    try:
        st = path.stat()
    except FileNotFoundError:
        st = None
    except OSError as exc:
        raise ConfigError(f"{what} {path}: {exc.strerror or exc}") from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise ConfigError(f"{what} {path}: is a directory; give a file name ending in {' or '.join(extensions)}")
    if st is not None and stat.S_ISCHR(st.st_mode):
        return path  # a device: written as it is (see write_atomic)
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise ConfigError(f"{what} {path}: not a regular file")
    if path.suffix.lower() not in extensions:
        raise ConfigError(f"{what} {path}: the file name must end in {' or '.join(extensions)}")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        raise ConfigError(f"{what} {path}: directory {parent} does not exist")
    return path


def _file_mode() -> int:
    """0666 less the process's umask (what ``open()`` would have made)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def write_atomic(path: Path, data: bytes | str, *, durable: bool = True) -> Path:
    """Write ``data`` to ``path`` via a temporary file and a rename; ConfigError on any OS error.

    The rename makes the write atomic (a reader sees the old file or the new, never half); ``durable``
    adds an fsync before it, so the new file also survives a power cut. A simulated run's records pass
    ``durable=False``, as its recorder and checkpoints do (~6 ms an fsync here, three at a dry-run's end).
    """
    path = Path(path)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    try:
        if path.exists() and stat.S_ISCHR(path.stat().st_mode):
            with open(path, "wb") as f:
                f.write(raw)
                f.flush()
            return path
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent or Path("."))
    except OSError as exc:
        raise ConfigError(f"cannot write {path}: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(raw)
            f.flush()
            if durable:
                os.fsync(f.fileno())
        os.chmod(tmp, _file_mode())  # mkstemp makes 0600; an output file is as readable as any other
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise ConfigError(f"cannot write {path}: {exc.strerror or exc}") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
