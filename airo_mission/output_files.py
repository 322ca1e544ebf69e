"""Writing what a command outputs: strict JSON, atomic files, and plot paths that mean what they say.

* :func:`json_text` is the only JSON a command prints or writes: a NaN or an
  infinity (a physics result gone wrong) becomes ``null`` instead of the
  invalid tokens ``NaN``/``Infinity`` that ``json.dumps`` emits by default,
  and ``allow_nan=False`` makes any that slip past an error, not bad output.
* :func:`write_text_atomic` and :func:`save_figure_atomic` write a temporary
  file beside the target and rename it over the target, so a reader (or a
  full disk, or a kill) sees the old file or the whole new one, never half,
  and a failure leaves no stray temporary file.
* :func:`check_figure_path` refuses, before any work, a plot path that would
  not be written as named: a directory, a name without a known extension
  (matplotlib would append ``.png`` and write another file), a device or
  FIFO (``/dev/full``; renaming over it would replace the device).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TextIO

from airo_mission.errors import ConfigError

__all__ = ["json_text", "finite_or_none", "write_text_atomic", "atomic_output", "save_figure_atomic", "check_figure_path",
           "FIGURE_FORMATS"]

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


@contextmanager
def _direct_output(target: Path, encoding: str) -> Iterator[TextIO]:
    try:
        with open(target, "w", encoding=encoding) as fh:
            yield fh
    except OSError as exc:
        raise _cannot_write(target, exc) from None


@contextmanager
def atomic_output(path: str | Path, encoding: str = "utf-8") -> Iterator[TextIO]:
    """A text file to write into; it replaces ``path`` only when the block ends without an error.

    A device or FIFO (``-o /dev/stdout``, a pipe to another tool) is written
    directly: there is nothing to replace half-way, and renaming over it
    would replace the device node itself.
    """
    target = Path(path)
    if target.is_dir():
        raise ConfigError(f"cannot write {target}: is a directory")
    if target.exists() and not target.is_file():
        with _direct_output(target, encoding) as fh:
            yield fh
        return
    tmp = _temp_path(target)
    try:
        with open(tmp, "w", encoding=encoding) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise _cannot_write(target, exc) from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically; ConfigError naming the path and the cause."""
    with atomic_output(path) as fh:
        fh.write(text)
    return Path(path)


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
