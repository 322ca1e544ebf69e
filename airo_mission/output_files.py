"""Writing what a command outputs: strict JSON, atomic files, and plot paths that mean what they say.

* :func:`json_text` is the only JSON a command prints or writes: a NaN or an
  infinity (a physics result gone wrong) becomes ``null`` instead of the
  invalid tokens ``NaN``/``Infinity`` that ``json.dumps`` emits by default,
  and ``allow_nan=False`` makes any that slip past an error, not bad output.
* :func:`write_atomic` (bytes or text), :func:`write_text_atomic`,
  :func:`atomic_output` (a file to stream into) and :func:`save_figure_atomic`
  are the one way anything is written: a temporary file beside the target,
  flushed (and fsynced unless ``durable=False``: a simulated run's records),
  then renamed over the target, so a reader (or a full disk, or a kill) sees
  the old file or the whole new one, never half, and a failure leaves no
  stray temporary file. A device or FIFO (``/dev/full``, ``-o /dev/stdout``)
  is written directly: renaming over it would replace the device node.
* :func:`check_output` refuses, before any work, an output path of the wrong
  kind (a directory, a missing parent, the wrong extension).
* :func:`check_figure_path` refuses, before any work, a plot path that would
  not be written as named: a directory, a name without a known extension
  (matplotlib would append ``.png`` and write another file), a device or
  FIFO (``/dev/full``; renaming over it would replace the device).
"""

from __future__ import annotations

import json
import math
import os
import stat
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import IO, Any, TextIO, cast

from airo_mission.errors import ConfigError

__all__ = ["json_text", "finite_or_none", "write_atomic", "write_text_atomic", "atomic_output", "save_figure_atomic",
           "check_output", "check_figure_path", "FIGURE_FORMATS"]

#: Plot formats by file extension (what matplotlib's Agg canvas writes).
FIGURE_FORMATS = {".png": "png", ".pdf": "pdf", ".svg": "svg"}


def finite_or_none(value: Any) -> Any:
    """``value`` with every non-finite float (at any depth of dicts, lists and tuples) replaced by None."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite_or_none(v) for v in value]
    if hasattr(value, "item") and hasattr(value, "dtype"):  # a numpy scalar
        return finite_or_none(value.item())
    return value


def json_text(doc: Any, *, indent: int | None = 2) -> str:
    """Strict JSON of ``doc`` (non-finite numbers as null), without a trailing newline."""
    return json.dumps(finite_or_none(doc), indent=indent, allow_nan=False)


def _temp_path(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def _cannot_write(path: Path, exc: OSError) -> ConfigError:
    return ConfigError(f"cannot write {path}: {exc.strerror or exc}")


def _file_mode() -> int:
    """0666 less the process's umask (what ``open()`` would have made)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


@contextmanager
def _replacing(target: Path, mode: str, encoding: str | None, durable: bool) -> Iterator[IO[Any]]:
    """A file to write into that replaces ``target`` (atomically) only when the block ends without an error."""
    try:
        if target.is_dir():
            raise ConfigError(f"cannot write {target}: is a directory")
        direct = target.exists() and not target.is_file()  # a device or FIFO: nothing to replace half-way
        if direct:
            fh = open(target, mode, encoding=encoding)  # noqa: SIM115 - closed below
        else:
            fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent or Path("."))
            fh = os.fdopen(fd, mode, encoding=encoding)
    except OSError as exc:
        raise _cannot_write(target, exc) from None
    if direct:
        try:
            with fh:
                yield fh
        except OSError as exc:
            raise _cannot_write(target, exc) from None
        return
    tmp = Path(tmp_name)
    try:
        with fh:
            yield fh
            fh.flush()
            if durable:
                os.fsync(fh.fileno())
        os.chmod(tmp, _file_mode())  # mkstemp makes 0600; an output file is as readable as any other
        os.replace(tmp, target)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise _cannot_write(target, exc) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


@contextmanager
def atomic_output(path: str | Path, encoding: str = "utf-8", *, durable: bool = True) -> Iterator[TextIO]:
    """A text file to write into; it replaces ``path`` only when the block ends without an error."""
    with _replacing(Path(path), "w", encoding, durable) as fh:
        yield cast(TextIO, fh)  # opened in text mode


def write_atomic(path: str | Path, data: bytes | str, *, durable: bool = True) -> Path:
    """Write ``data`` (text as UTF-8) to ``path`` atomically; ConfigError naming the path and the cause.

    ``durable=False``: atomic by the rename alone, without the fsync that only guards a power cut (a
    simulated run's records: ~6 ms a file on this machine's ext4).
    """
    raw = data.encode("utf-8") if isinstance(data, str) else data
    with _replacing(Path(path), "wb", None, durable) as fh:
        fh.write(raw)
    return Path(path)


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; ConfigError naming the path and the cause."""
    return write_atomic(path, text)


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


def check_figure_path(path: str | Path, option: str = "--plot") -> Path:
    """The path if a figure can be written there exactly as named, else a one-line ConfigError."""
    p = Path(path)
    if str(path).endswith(os.sep) or p.is_dir():
        raise ConfigError(f"{option} {path}: is a directory; give a file name such as {p / 'plot.png'}")
    if p.suffix.lower() not in FIGURE_FORMATS:
        known = ", ".join(FIGURE_FORMATS)
        raise ConfigError(f"{option} {path}: the file name must end in one of {known} (the format follows it)")
    if p.exists() and not p.is_file():
        raise ConfigError(f"{option} {path}: exists and is not a regular file")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise ConfigError(f"{option} {path}: the directory {parent} does not exist")
    return p


def save_figure_atomic(fig: Any, path: str | Path, **savefig_kwargs: Any) -> Path:
    """``fig.savefig`` into a temporary file, then rename over ``path`` (format from its extension)."""
    target = check_figure_path(path, option="plot")
    tmp = _temp_path(target)
    try:
        fig.savefig(tmp, format=FIGURE_FORMATS[target.suffix.lower()], **savefig_kwargs)
        os.replace(tmp, target)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise _cannot_write(target, exc) from None
    return target
