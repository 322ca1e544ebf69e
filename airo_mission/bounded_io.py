"""Bounded readers for the files of a run directory: JSON, JSON Lines and CSV that cannot exhaust anything.

A run directory can be damaged (a crash, a full disk) or tampered with, and
``summarize``, ``plot``, ``report`` and ``run --resume`` read it. Python's
own readers fail on hostile input with a RecursionError (deeply nested
JSON), a ValueError past the 4,300-digit integer limit, a UnicodeDecodeError
(binary bytes), or just allocate (a 10 GB file, a 1 GB CSV field). Every
reader here caps the file size, the nesting depth, the digits of a number,
the fields of a CSV row and the characters of a field, refuses NaN and
Infinity (not JSON), and reports any of these as one :class:`RunFileError`
naming the file and the line: ``runs/x/events.jsonl:17: nesting deeper
than 64``. A JSON Lines file may end in a partial line (a crash mid-write):
it is dropped and counted, as the recorder's own rebuild does.

Functions: :func:`read_capped` (bytes), :func:`read_json`,
:func:`read_jsonl`, :func:`read_csv`, and :func:`check_run_files`, which
reads every engine file of a run directory through them (what the commands
call before handing a directory to the engine).
"""

from __future__ import annotations

import csv
import io
import json
import os
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from airo_mission.errors import ConfigError
from airo_mission.printable import printable

__all__ = [
    "RunFileError",
    "Limits",
    "DEFAULT_LIMITS",
    "read_capped",
    "read_at_most",
    "read_json",
    "read_jsonl",
    "read_csv",
    "check_run_files",
]


class RunFileError(ConfigError):
    """A run-directory file that cannot be read safely: too big, too deep, not UTF-8, not JSON/CSV."""


@dataclass(frozen=True)
class Limits:
    """The caps of every bounded reader (defaults: :data:`DEFAULT_LIMITS`)."""

    #: a 24 h run at 50 ms is ~130 MB of telemetry; nothing in a run directory is bigger
    max_bytes: int = 512 << 20
    #: the deepest engine document (an event with a nested detection) is 4 levels deep
    max_depth: int = 64
    #: digits of one JSON number: a 63-bit seed has 19
    max_number_chars: int = 100
    #: fields of one CSV row (the telemetry has ~20 columns)
    max_fields: int = 256
    #: characters of one CSV field or one JSON Lines line
    max_line_chars: int = 1 << 20


DEFAULT_LIMITS = Limits()


def _where(path: Path, line: int | None = None) -> str:
    return f"{printable(path)}:{line}" if line is not None else printable(path)


def read_at_most(fh: Any, n: int, chunk: int = 1 << 20) -> bytes:
    """At most ``n`` bytes of ``fh``, in chunks: ``fh.read(n)`` allocates ``n`` bytes first (512 MiB for a 2 kB file)."""
    parts: list[bytes] = []
    left = n
    while left > 0:
        part = fh.read(min(chunk, left))
        if not part:
            break
        parts.append(part)
        left -= len(part)
    return b"".join(parts)


def read_capped(path: str | Path, limits: Limits = DEFAULT_LIMITS) -> bytes:
    """The bytes of a regular file of at most ``limits.max_bytes``; RunFileError otherwise.

    Opened non-blocking and checked on the descriptor, so a FIFO or a device
    swapped in for a run file is refused instead of blocking or streaming forever.
    """
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise RunFileError(f"cannot read {_where(p)}: {exc.strerror or exc}") from None
    with os.fdopen(fd, "rb") as fh:
        info = os.fstat(fh.fileno())
        if not stat.S_ISREG(info.st_mode):
            raise RunFileError(f"{_where(p)}: not a regular file")
        if info.st_size > limits.max_bytes:
            raise RunFileError(f"{_where(p)}: {info.st_size} bytes, over the cap of {limits.max_bytes}")
        data = read_at_most(fh, limits.max_bytes + 1)
    if len(data) > limits.max_bytes:  # grew while we read
        raise RunFileError(f"{_where(p)}: over the cap of {limits.max_bytes} bytes")
    return data


def _decode(data: bytes, path: Path, first_line: int = 1) -> str:
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = first_line + data.count(b"\n", 0, exc.start)
        raise RunFileError(f"{_where(path, line)}: bytes that are not UTF-8 (offset {exc.start})") from None


def _depth_ok(value: Any, max_depth: int) -> bool:
    """Nesting depth of a parsed document at most ``max_depth`` (iterative: no recursion of our own)."""
    stack: list[tuple[Any, int]] = [(value, 1)]
    while stack:
        node, depth = stack.pop()
        if isinstance(node, dict | list):
            if depth > max_depth:
                return False
            children = node.values() if isinstance(node, dict) else node
            stack.extend((child, depth + 1) for child in children if isinstance(child, dict | list))
    return True


def _loads(text: str, path: Path, line: int | None, limits: Limits) -> Any:
    where = _where(path, line)

    def number(kind: type) -> Any:
        def parse(token: str) -> Any:
            if len(token) > limits.max_number_chars:
                raise RunFileError(f"{where}: a number of {len(token)} characters (cap {limits.max_number_chars})")
            return kind(token)

        return parse

    def constant(token: str) -> Any:
        raise RunFileError(f"{where}: {token} is not valid JSON")

    try:
        doc = json.loads(text, parse_int=number(int), parse_float=number(float), parse_constant=constant)
    except RecursionError:
        raise RunFileError(f"{where}: nesting deeper than {limits.max_depth}") from None
    except json.JSONDecodeError as exc:
        at = _where(path, line if line is not None else exc.lineno)
        raise RunFileError(f"{at}: not JSON ({exc.msg}, column {exc.colno})") from None
    if not _depth_ok(doc, limits.max_depth):
        raise RunFileError(f"{where}: nesting deeper than {limits.max_depth}")
    return doc


def read_json(path: str | Path, limits: Limits = DEFAULT_LIMITS) -> Any:
    """One JSON document, bounded (see the module docstring)."""
    p = Path(path)
    return _loads(_decode(read_capped(p, limits), p), p, None, limits)


def read_jsonl(path: str | Path, limits: Limits = DEFAULT_LIMITS) -> tuple[list[Any], int]:
    """The documents of a JSON Lines file and how many partial trailing lines were dropped (0 or 1).

    Blank lines are skipped; any other line that is not a bounded JSON
    document is a RunFileError naming its line.
    """
    p = Path(path)
    data = read_capped(p, limits)
    complete, _, tail = data.rpartition(b"\n")
    dropped = 1 if tail.strip() else 0
    docs: list[Any] = []
    if not complete and not data.endswith(b"\n"):
        return docs, dropped
    for number, raw in enumerate(complete.split(b"\n"), start=1):
        if not raw.strip():
            continue
        if len(raw) > limits.max_line_chars:
            raise RunFileError(f"{_where(p, number)}: a line of {len(raw)} bytes (cap {limits.max_line_chars})")
        docs.append(_loads(_decode(raw, p, number), p, number, limits))
    return docs, dropped


def read_csv(path: str | Path, limits: Limits = DEFAULT_LIMITS) -> tuple[list[str], list[list[str]], int]:
    """Header, complete rows and dropped partial trailing lines of a CSV file, bounded."""
    p = Path(path)
    data = read_capped(p, limits)
    complete, _, tail = data.rpartition(b"\n")
    dropped = 1 if tail.strip() else 0
    if not complete and not data.endswith(b"\n"):
        raise RunFileError(f"{_where(p)}: no complete line (not a CSV file, or empty)")
    text = _decode(complete + b"\n", p)
    if "\0" in text:
        line = text.count("\n", 0, text.index("\0")) + 1
        raise RunFileError(f"{_where(p, line)}: a NUL byte (binary data, not CSV)")
    reader = csv.reader(io.StringIO(text, newline=""))
    rows: list[list[str]] = []
    old = csv.field_size_limit()
    csv.field_size_limit(limits.max_line_chars)
    try:
        for row in reader:
            if len(row) > limits.max_fields:
                raise RunFileError(f"{_where(p, reader.line_num)}: {len(row)} fields (cap {limits.max_fields})")
            rows.append(row)
    except csv.Error as exc:
        raise RunFileError(f"{_where(p, reader.line_num)}: not CSV ({exc})") from None
    finally:
        csv.field_size_limit(old)
    if not rows:
        raise RunFileError(f"{_where(p)}: no header line")
    return rows[0], rows[1:], dropped


def _run_events(path: Path, limits: Limits) -> None:
    """events.jsonl through the one run reader (telemetry/record.py: its bad-line policy and memory cap)."""
    from airo_mission.telemetry.record import read_events

    try:
        read_events(path.parent)
    except RunFileError:
        raise
    except ConfigError as exc:
        raise RunFileError(str(exc)) from None


def _run_telemetry(path: Path, limits: Limits) -> None:
    """telemetry.csv streamed by the one run reader (not a list of rows: ~17 bytes of RAM per byte of CSV)."""
    from airo_mission.telemetry.record import read_telemetry

    try:
        read_telemetry(path.parent, columns=("t_s",))
    except RunFileError:
        raise
    except ConfigError as exc:
        raise RunFileError(str(exc)) from None


#: The engine's files in a run directory and how each is read.
_RUN_FILES = {
    "summary.json": read_json,
    "checkpoint.json": read_json,
    "events.jsonl": _run_events,
    "telemetry.csv": _run_telemetry,
}


def check_run_files(run_dir: str | Path, limits: Limits = DEFAULT_LIMITS) -> list[str]:
    """Read every engine file present in ``run_dir`` through the bounded readers; the names found.

    A RunFileError (exit 2, one line naming the file and line) for the first
    file that is not safe to hand to the engine's own readers. Missing files
    are not an error here: whoever needs one says so.
    """
    d = Path(run_dir)
    found = []
    for name, reader in _RUN_FILES.items():
        path = d / name
        if path.exists() or path.is_symlink():
            reader(path, limits)  # type: ignore[operator]
            found.append(name)
    return found
