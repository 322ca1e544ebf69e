"""Safe YAML reading for mission and pipe files, with a position for every value.

The file is read as libyaml *events* (never constructed by PyYAML), and plain
Python data is built here, so that:

* no tag can build an object: only the core tags (str, int, float, bool,
  null, map, seq) are accepted, explicit or implicit;
* aliases and anchors are rejected at the point they appear, before anything
  is expanded, so an alias bomb costs nothing;
* duplicate keys are errors (PyYAML silently keeps the last one);
* only regular files are read (a FIFO or device is refused before reading);
* file size, nesting depth and node count are capped;
* YAML 1.1 surprises are caught: ``012`` (octal) and ``1:30`` (base 60) are
  errors with a hint, and ``no``/``yes``/``on``/``off`` (booleans) or ``1e3``
  (text) carry a hint that is shown if the schema then rejects the value;
* every key and value gets its 1-based line and column (:class:`PositionMap`).
"""

from __future__ import annotations

import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from airo_mission.errors import ErrorItem, MissionFileError
from airo_mission.mission.positions import PathT, PositionMap

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_DEPTH",
    "MAX_NODES",
    "ParsedYaml",
    "read_text",
    "decode_text",
    "parse_yaml",
]

MAX_FILE_BYTES = 1 << 20
"""A mission file over 1 MiB is certainly a mistake (a typical one is ~1 KB)."""
MAX_DEPTH = 64
MAX_NODES = 100_000

_Loader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

_CORE = "tag:yaml.org,2002:"
_SCALAR_TAGS = {_CORE + t for t in ("str", "int", "float", "bool", "null")}
# Implicit tags that YAML 1.1 resolves but mission files read as plain text.
_AS_TEXT = {_CORE + "timestamp", _CORE + "value", _CORE + "merge"}
_OCTAL = re.compile(r"[-+]?0[0-7_]+$")
_YAML11_BOOL_WORDS = {"yes", "no", "on", "off"}


@dataclass
class ParsedYaml:
    """Plain data of one YAML document with positions, non-fatal errors and hints."""

    file: str
    data: Any
    positions: PositionMap
    errors: list[ErrorItem] = field(default_factory=list)
    hints: dict[PathT, tuple[str, str]] = field(default_factory=dict)
    """(kind, hint) by path: kind ``text`` shows when text was expected, ``number`` when a
    number was, ``any`` for every type error."""
    flagged: set[PathT] = field(default_factory=set)
    """Paths already reported here; later checks do not report them again."""


class _Fatal(Exception):
    def __init__(self, line: int, column: int, message: str, path: PathT = ()) -> None:
        super().__init__(message)
        self.line, self.column, self.message, self.path = line, column, message, path


def _fail(file: str, line: int, column: int, message: str, path: str = "") -> MissionFileError:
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
        raise _fail(name, 0, 0, "file not found") from None
    except IsADirectoryError:
        raise _fail(name, 0, 0, "is a directory, not a mission file") from None
    except OSError as exc:
        raise _fail(name, 0, 0, f"cannot read: {exc.strerror or exc}") from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise _fail(name, 0, 0, "is a directory, not a mission file")
        if not stat.S_ISREG(st.st_mode):
            raise _fail(name, 0, 0, f"is not a regular file ({_file_kind(st.st_mode)}): not a mission file")
        if st.st_size > MAX_FILE_BYTES:
            raise _fail(name, 0, 0, f"file is larger than {MAX_FILE_BYTES // 1024} KiB: not a mission file")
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
        raise _fail(name, 0, 0, f"cannot read: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    if len(raw) > MAX_FILE_BYTES:  # grew after the stat
        raise _fail(name, 0, 0, f"file is larger than {MAX_FILE_BYTES // 1024} KiB: not a mission file")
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
        raise _fail(file, 0, 0, f"file is larger than {MAX_FILE_BYTES // 1024} KiB: not a mission file")
    if raw.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise _fail(file, 1, 1, "UTF-16 text; save the file as UTF-8")
    nul = raw.find(b"\x00")
    if nul >= 0:
        line, col = _line_col(raw, nul)
        raise _fail(file, line, col, "binary file (contains NUL bytes), not YAML text")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, col = _line_col(raw, exc.start)
        raise _fail(
            file, line, col, f"not UTF-8 text (byte 0x{raw[exc.start]:02x}); save the file as UTF-8"
        ) from None
    return text[1:] if text.startswith("\ufeff") else text


def _has_tab(text: str, line: int, col: int) -> bool:
    """Whether the line of a syntax error has a tab at or before the error's column."""
    lines = text.split("\n", line)
    return 0 < line <= len(lines) and "\t" in lines[line - 1][: max(col, 1)]


def _syntax_message(exc: yaml.MarkedYAMLError, tab: bool = False) -> str:
    problem = exc.problem or "invalid YAML"
    if tab or "\\t" in problem:
        return f"YAML syntax error: {problem} (tabs cannot indent YAML; use spaces)"
    if exc.context and exc.context_mark is not None:
        return (
            f"YAML syntax error: {problem} ({exc.context} at line {exc.context_mark.line + 1}, "
            f"column {exc.context_mark.column + 1})"
        )
    return f"YAML syntax error: {problem}"


def parse_yaml(text: str, file: str, *, what: str = "mission file") -> ParsedYaml:
    """Plain data and positions of the single YAML document in ``text``.

    Raises MissionFileError for syntax errors, forbidden tags, aliases, caps
    and empty documents; duplicate keys and YAML 1.1 numbers are collected in
    :attr:`ParsedYaml.errors` so that the rest of the file is still checked.
    """
    if len(text) > MAX_FILE_BYTES:
        raise _fail(file, 0, 0, f"file is larger than {MAX_FILE_BYTES // 1024} KiB: not a {what}")
    if "\x00" in text:
        raise _fail(file, 0, 0, "binary file (contains NUL bytes), not YAML text")
    parsed = ParsedYaml(file, None, PositionMap())
    loader = _Loader(text)
    try:
        parsed.data = _build(loader, parsed)
    except _Fatal as exc:
        raise MissionFileError(
            file, [*parsed.errors, ErrorItem(file, exc.line, exc.column, _dotted(exc.path), exc.message)]
        ) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark is not None else (0, 0)
        raise _fail(file, line, col, _syntax_message(exc, _has_tab(text, line, col))) from None
    except yaml.reader.ReaderError as exc:  # a control character: no mark, an offset
        before = text[: max(exc.position, 0)]
        line, col = before.count("\n") + 1, len(before) - (before.rfind("\n") + 1) + 1
        char = exc.character if isinstance(exc.character, int) else ord(str(exc.character)[:1] or "?")
        raise _fail(file, line, col, f"control character U+{char:04X} is not allowed in YAML text"
                    ) from None
    except yaml.YAMLError as exc:
        raise _fail(file, 0, 0, f"YAML error: {exc}") from None
    except RecursionError:  # pragma: no cover - depth cap comes first
        raise _fail(file, 0, 0, "nested too deeply") from None
    finally:
        loader.dispose()
    if parsed.data is None:
        raise _fail(file, 1, 1, f"the file is empty: a {what} is a mapping of fields")
    if not isinstance(parsed.data, dict):
        kind = "a list" if isinstance(parsed.data, list) else "a single value"
        line, col = parsed.positions.values.get((), (1, 1))
        raise _fail(file, line, col, f"a {what} is a mapping of fields (name: value), found {kind}")
    return parsed


def _dotted(path: PathT) -> str:
    return ".".join(str(p) for p in path)


class _Frame:
    __slots__ = ("obj", "path", "key", "key_pos")

    def __init__(self, obj: dict[str, Any] | list[Any], path: PathT) -> None:
        self.obj = obj
        self.path = path
        self.key: str | None = None
        self.key_pos: tuple[int, int] = (0, 0)


def _pos(event: Any) -> tuple[int, int]:
    return event.start_mark.line + 1, event.start_mark.column + 1


def _build(loader: Any, parsed: ParsedYaml) -> Any:
    """Walk the event stream once, building dicts, lists and scalars."""
    stack: list[_Frame] = []
    root: Any = None
    documents = 0
    nodes = 0
    positions = parsed.positions
    while loader.check_event():
        event = loader.get_event()
        etype = type(event)
        if etype is yaml.DocumentStartEvent:
            documents += 1
            if documents > 1:
                raise _Fatal(*_pos(event), "a mission file holds one YAML document; found a second (---)")
            continue
        if etype in (yaml.StreamStartEvent, yaml.StreamEndEvent, yaml.DocumentEndEvent):
            continue
        if etype in (yaml.MappingEndEvent, yaml.SequenceEndEvent):
            frame = stack.pop()
            if not stack:
                root = frame.obj
            continue
        # A node: scalar, alias, mapping start or sequence start.
        line, col = _pos(event)
        parent = stack[-1] if stack else None
        is_key = parent is not None and isinstance(parent.obj, dict) and parent.key is None
        if parent is None:
            path: PathT = ()
        elif isinstance(parent.obj, list):
            path = (*parent.path, len(parent.obj))
        elif is_key:
            path = parent.path
        else:
            path = (*parent.path, parent.key or "")
        if etype is yaml.AliasEvent:
            raise _Fatal(line, col, f"aliases (*{event.anchor}) are not allowed in mission files; "
                         "write the value out", path)
        if event.anchor is not None:
            raise _Fatal(line, col, f"anchors (&{event.anchor}) and aliases are not allowed in "
                         "mission files; write the value out", path)
        nodes += 1
        if nodes > MAX_NODES:
            raise _Fatal(line, col, f"more than {MAX_NODES} values: not a mission file")
        if is_key:
            assert parent is not None
            if etype is not yaml.ScalarEvent:
                raise _Fatal(line, col, "a key must be a plain name, not a mapping or a list", path)
            key = _key_text(loader, event, line, col, path)
            if key in parent.obj:
                first = positions.keys.get((*parent.path, key), (0, 0))
                parsed.errors.append(ErrorItem(
                    parsed.file, line, col, _dotted((*parent.path, key)),
                    f"duplicate key '{key}' (first written at line {first[0]}); "
                    "each key may appear once",
                ))
                parsed.flagged.add((*parent.path, key))
            parent.key = key
            parent.key_pos = (line, col)
            positions.keys[(*parent.path, key)] = (line, col)
            continue
        positions.values[path] = (line, col)
        if etype is yaml.ScalarEvent:
            value = _scalar(loader, event, parsed, path, line, col)
            if parent is None:
                root = value
            else:
                _attach(parent, value)
            continue
        # Mapping or sequence start.
        if len(stack) >= MAX_DEPTH:
            raise _Fatal(line, col, f"nested more than {MAX_DEPTH} levels deep: not a mission file")
        tag = event.tag
        if etype is yaml.MappingStartEvent:
            if tag not in (None, "!", _CORE + "map"):
                raise _Fatal(line, col, _tag_message(tag), path)
            container: dict[str, Any] | list[Any] = {}
        else:
            if tag not in (None, "!", _CORE + "seq"):
                raise _Fatal(line, col, _tag_message(tag), path)
            container = []
        if parent is not None:
            _attach(parent, container)
        stack.append(_Frame(container, path))
    return root


def _attach(parent: _Frame, value: Any) -> None:
    if isinstance(parent.obj, list):
        parent.obj.append(value)
    else:
        parent.obj[parent.key or ""] = value
        parent.key = None


def _tag_message(tag: str) -> str:
    shown = "!!" + tag[len(_CORE):] if tag.startswith(_CORE) else tag
    return (
        f"tag '{shown}' is not allowed in mission files: only plain values, lists and mappings "
        "(tags that build objects are refused)"
    )


def _key_text(loader: Any, event: Any, line: int, col: int, path: PathT) -> str:
    tag = event.tag
    if tag not in (None, "!") and tag not in _SCALAR_TAGS:
        raise _Fatal(line, col, _tag_message(tag), path)
    if tag is None and event.implicit[0] and event.value == "<<":
        raise _Fatal(line, col, "merge keys (<<) are not allowed in mission files", path)
    return str(event.value)


def _scalar(loader: Any, event: Any, parsed: ParsedYaml, path: PathT, line: int, col: int) -> Any:
    raw: str = event.value
    tag = event.tag
    plain = bool(event.implicit[0]) and tag in (None, "!")
    if tag is None or tag == "!":
        tag = loader.resolve(yaml.ScalarNode, raw, event.implicit)
    if tag in _AS_TEXT:
        tag = _CORE + "str"
    if tag not in _SCALAR_TAGS:
        raise _Fatal(line, col, _tag_message(tag), path)
    if tag == _CORE + "str":
        if plain and _looks_numeric(raw):
            parsed.hints[path] = ("number",
                f"YAML 1.1 reads {raw} as text, not a number: write it with a decimal point and a "
                f"signed exponent (e.g. {_float_hint(raw)}) or as a plain number"
            )
        return raw
    node = yaml.ScalarNode(tag, raw, event.start_mark, event.end_mark, event.style)
    try:
        if tag == _CORE + "null":
            value: Any = None
        elif tag == _CORE + "bool":
            value = loader.construct_yaml_bool(node)
        elif tag == _CORE + "int":
            value = loader.construct_yaml_int(node)
        else:
            value = loader.construct_yaml_float(node)
    except (ValueError, KeyError, yaml.YAMLError):
        raise _Fatal(line, col, f"'{raw}' cannot be read as !!{tag[len(_CORE):]}", path) from None
    if plain and tag == _CORE + "int" and (":" in raw or _OCTAL.match(raw)):
        kind = "base-60 number" if ":" in raw else "octal number"
        parsed.errors.append(ErrorItem(
            parsed.file, line, col, _dotted(path),
            f"YAML 1.1 reads {raw} as the {kind} {value}: write {value} if you mean that "
            f"number, or '{raw}' in quotes for text",
        ))
        parsed.flagged.add(path)
        return raw
    if plain and tag == _CORE + "float" and ":" in raw:
        parsed.errors.append(ErrorItem(
            parsed.file, line, col, _dotted(path),
            f"YAML 1.1 reads {raw} as the base-60 number {value}: write {value} if you mean that "
            f"number, or '{raw}' in quotes for text",
        ))
        parsed.flagged.add(path)
        return raw
    if tag == _CORE + "bool" and plain:
        word = raw.lower()
        if word in _YAML11_BOOL_WORDS:
            parsed.hints[path] = ("text",
                f"YAML 1.1 reads {raw} as the boolean {str(value).lower()}; "
                f"write '{raw}' in quotes if you mean the text")
        else:
            parsed.hints[path] = ("text", f"{raw} is read as a boolean; write '{raw}' in quotes")
    elif tag == _CORE + "null" and plain:
        parsed.hints[path] = ("any", "the value is empty: YAML reads nothing, ~ and null as no value")
    elif tag in (_CORE + "int", _CORE + "float") and plain:
        parsed.hints[path] = ("text", f"{raw} is read as a number; write '{raw}' in quotes for text")
    return value


def _looks_numeric(raw: str) -> bool:
    try:
        float(raw.replace("_", ""))
    except ValueError:
        return False
    return raw.strip().lower().lstrip("+-") not in ("nan", "inf", "infinity")


def _float_hint(raw: str) -> str:
    try:
        return f"{float(raw):.1e}".replace("e+0", "e+").replace("e-0", "e-")
    except ValueError:  # pragma: no cover - guarded by _looks_numeric
        return "1.0e+3"
