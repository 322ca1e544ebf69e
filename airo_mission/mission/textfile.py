"""Reading a mission or pipe file's bytes safely: regular files only, capped, UTF-8.

Split from :mod:`.safe_yaml` (which parses the text): a FIFO, device or
directory is refused before any read, the size cap is checked on the open
descriptor, and binary or non-UTF-8 content is an error with its position.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from airo_mission.errors import ErrorItem, MissionFileError

__all__ = ["MAX_FILE_BYTES", "read_text", "decode_text", "fail"]

MAX_FILE_BYTES = 1 << 20
"""A mission file over 1 MiB is certainly a mistake (a typical one is ~1 KB)."""


def fail(file: str, line: int, column: int, message: str, path: str = "") -> MissionFileError:
    """One positioned error as the exception the loader raises."""
    return MissionFileError(file, [ErrorItem(file, line, column, path, message)])


def read_text(path: str | Path, file: str | None = None) -> tuple[str, bytes]:
    """The text and raw bytes of ``path``; MissionFileError for anything unreadable.

    Only a regular file is read: the file is opened without blocking
    (``O_NONBLOCK``: a FIFO would otherwise wait for a writer forever) and
    ``fstat``-ed on the open descriptor (no race with a swapped path), so a
    FIFO, socket or device (``/dev/zero``, a tty) is refused before any read,
    and the size cap is checked on the stat before the bounded read.
    """
    name = str(path) if file is None else file
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except FileNotFoundError:
        raise fail(name, 0, 0, "file not found") from None
    except IsADirectoryError:
        raise fail(name, 0, 0, "is a directory, not a mission file") from None
    except OSError as exc:
        raise fail(name, 0, 0, f"cannot read: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise fail(name, 0, 0, "is a directory, not a mission file")
        if not stat.S_ISREG(st.st_mode):
            raise fail(name, 0, 0, f"is not a regular file ({_file_kind(st.st_mode)}): not a mission file")
        if st.st_size > MAX_FILE_BYTES:
            raise fail(name, 0, 0, f"file is larger than {MAX_FILE_BYTES // 1024} KiB: not a mission file")
        chunks: list[bytes] = []
        left = MAX_FILE_BYTES + 1
        while left > 0:
            chunk = os.read(fd, min(left, 1 << 16))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
        raw = b"".join(chunks)
    except OSError as exc:
        raise fail(name, 0, 0, f"cannot read: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if len(raw) > MAX_FILE_BYTES:  # grew after the stat
        raise fail(name, 0, 0, f"file is larger than {MAX_FILE_BYTES // 1024} KiB: not a mission file")
    return decode_text(raw, name), raw


def _file_kind(mode: int) -> str:
    """A word for a non-regular file type, for the error message."""
    for test, word in ((stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return word
    return "not a plain file"


def _line_col(raw: bytes, offset: int) -> tuple[int, int]:
    line = raw.count(b"\n", 0, offset) + 1
    return line, offset - (raw.rfind(b"\n", 0, offset) + 1) + 1


def decode_text(raw: bytes, file: str) -> str:
    """UTF-8 text of ``raw`` (a BOM is dropped); binary or other encodings are errors."""
    if len(raw) > MAX_FILE_BYTES:
        raise fail(file, 0, 0, f"file is larger than {MAX_FILE_BYTES // 1024} KiB: not a mission file")
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise fail(file, 1, 1, "UTF-16 text; save the file as UTF-8")
    nul = raw.find(b"\x00")
    if nul >= 0:
        line, col = _line_col(raw, nul)
        raise fail(file, line, col, "binary file (contains NUL bytes), not YAML text")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, col = _line_col(raw, exc.start)
        raise fail(
            file, line, col, f"not UTF-8 text (byte 0x{raw[exc.start]:02x}); save the file as UTF-8"
        ) from None
    return text[1:] if text.startswith("\ufeff") else text
