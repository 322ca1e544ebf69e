"""Safe YAML reading for mission and pipe files, with a position for every value.

The file is read as libyaml *events* (never constructed by PyYAML), and plain
Python data is built here, so that:

* no tag can build an object: only the core tags (str, int, float, bool,
  null, map, seq) are accepted, explicit or implicit;
* aliases and anchors are rejected at the point they appear, before anything
  is expanded, so an alias bomb costs nothing;
* duplicate keys are errors (PyYAML silently keeps the last one);
* only regular files are read (a FIFO or device is refused before reading:
  :mod:`.textfile`);
* file size, nesting depth and node count are capped;
* YAML 1.1 surprises are caught (:mod:`.yaml_scalars`): ``012`` (octal),
  ``1:30`` (base 60) and other non-decimal numbers are errors with a hint,
  with or without an explicit tag (``!!int 012``), and ``no``/``yes``/``on``/
  ``off`` (booleans) or ``1e3`` (text) carry a hint that is shown if the
  schema then rejects the value;
* a decimal comma in a flow mapping (``{distance_m: 0,3}``, which YAML reads
  as ``0`` and a key ``3``) is an error that suggests ``0.3``;
* every key and value gets its 1-based line and column (:class:`PositionMap`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any

import yaml

from airo_mission.errors import ErrorItem, MissionFileError
from airo_mission.mission.positions import PathT, PositionMap
from airo_mission.mission.textfile import MAX_FILE_BYTES, decode_text, read_text
from airo_mission.mission.textfile import fail as _fail
from airo_mission.mission.yaml_scalars import CORE as _CORE
from airo_mission.mission.yaml_scalars import SCALAR_TAGS as _SCALAR_TAGS
from airo_mission.mission.yaml_scalars import ScalarFatal, read_scalar, tag_message

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_DEPTH",
    "MAX_NODES",
    "ParsedYaml",
    "read_text",
    "decode_text",
    "parse_yaml",
]

MAX_DEPTH = 64
MAX_NODES = 100_000

_Loader: Any = getattr(yaml, "CSafeLoader", yaml.SafeLoader)

_PLAIN_INT = re.compile(r"[-+]?[0-9]+$")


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


def parse_yaml(text: str, file: str, *, what: str = "mission file", root: type = dict) -> ParsedYaml:
    """Plain data and positions of the single YAML document in ``text`` (a mapping, or ``root``).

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
        parsed.data = _build(loader, parsed, text.split("\n"))
    except _Fatal as exc:
        raise MissionFileError(
            file, [*parsed.errors, ErrorItem(file, exc.line, exc.column, _dotted(exc.path), exc.message)]
        ) from None
    except (yaml.YAMLError, RecursionError) as exc:
        raise _yaml_failure(exc, text, file) from None
    finally:
        loader.dispose()
    _check_root(parsed, file, what, root)
    return parsed


def _yaml_failure(exc: BaseException, text: str, file: str) -> MissionFileError:
    """PyYAML's error (or a recursion too deep) as one positioned line."""
    if isinstance(exc, yaml.MarkedYAMLError):
        mark = exc.problem_mark or exc.context_mark
        line, col = (mark.line + 1, mark.column + 1) if mark is not None else (0, 0)
        return _fail(file, line, col, _syntax_message(exc, _has_tab(text, line, col)))
    if isinstance(exc, yaml.reader.ReaderError):  # a control character: no mark, an offset
        before = text[: max(exc.position, 0)]
        line, col = before.count("\n") + 1, len(before) - (before.rfind("\n") + 1) + 1
        char = exc.character if isinstance(exc.character, int) else ord(str(exc.character)[:1] or "?")
        return _fail(file, line, col, f"control character U+{char:04X} is not allowed in YAML text")
    if isinstance(exc, RecursionError):  # pragma: no cover - depth cap comes first
        return _fail(file, 0, 0, "nested too deeply")
    return _fail(file, 0, 0, f"YAML error: {exc}")


def _check_root(parsed: ParsedYaml, file: str, what: str, root: type) -> None:
    """The document is not empty and is ``root`` (a mapping for missions and pipes)."""
    shape = "a mapping of fields (name: value)" if root is dict else "a list"
    if parsed.data is None:
        empty = "a mapping of fields" if root is dict else "a list"
        raise _fail(file, 1, 1, f"the file is empty: a {what} is {empty}")
    if not isinstance(parsed.data, root):
        data = parsed.data
        kind = "a mapping" if isinstance(data, dict) else "a list" if isinstance(data, list) else "a single value"
        line, col = parsed.positions.values.get((), (1, 1))
        raise _fail(file, line, col, f"a {what} is {shape}, found {kind}")


def _dotted(path: PathT) -> str:
    return ".".join(str(p) for p in path)


class _Frame:
    __slots__ = ("obj", "path", "key", "key_pos", "flow", "last_int", "drop")

    def __init__(self, obj: dict[str, Any] | list[Any], path: PathT, flow: bool = False) -> None:
        self.obj = obj
        self.path = path
        self.key: str | None = None
        self.key_pos: tuple[int, int] = (0, 0)
        self.flow = flow
        #: (raw, path, position, end line, end column) of the last plain integer value
        self.last_int: tuple[str, PathT, tuple[int, int], int, int] | None = None
        #: the current key is the tail of a decimal comma (``{x: 0,3}``): drop it and its value
        self.drop = False


def _decimal_comma(parent: _Frame, event: Any, lines: list[str]) -> tuple[str, PathT, tuple[int, int]] | None:
    """``{distance_m: 0,3}`` reads as ``distance_m: 0`` and a key ``3``: (error, value path, position).

    Only a comma with digits right on both sides inside a flow mapping counts
    (``{a: 1, b: 2}`` has a space and a name after its comma).
    """
    last = parent.last_int
    parent.last_int = None
    if not (parent.flow and last is not None and event.implicit[0] and event.tag in (None, "!")
            and event.value.isdigit()):
        return None
    raw, vpath, vpos, end_line, end_col = last
    mark = event.start_mark
    text = lines[end_line] if 0 <= end_line < len(lines) else ""
    if (mark.line, mark.column) != (end_line, end_col + 1) or text[end_col:end_col + 1] != ",":
        return None
    return (f"{raw},{event.value} is read as {raw} followed by a key '{event.value}' (inside {{ }} "
            f"a comma separates entries): write {raw}.{event.value} with a decimal point", vpath, vpos)


def _pos(event: Any) -> tuple[int, int]:
    return event.start_mark.line + 1, event.start_mark.column + 1


def _build(loader: Any, parsed: ParsedYaml, lines: list[str]) -> Any:
    """Walk the event stream once, building dicts, lists and scalars."""
    return _Builder(loader, parsed, lines).run()


_SKIPPED_EVENTS = (yaml.StreamStartEvent, yaml.StreamEndEvent, yaml.DocumentEndEvent)
_END_EVENTS = (yaml.MappingEndEvent, yaml.SequenceEndEvent)


class _Builder:
    """One pass over PyYAML's events: the plain data, every node's position, the errors on the way."""

    def __init__(self, loader: Any, parsed: ParsedYaml, lines: list[str]) -> None:
        self.loader, self.parsed, self.lines = loader, parsed, lines
        self.stack: list[_Frame] = []
        self.root: Any = None
        self.documents = 0
        self.nodes = 0

    def run(self) -> Any:
        loader = self.loader
        while loader.check_event():
            event = loader.get_event()
            etype = type(event)
            if etype is yaml.DocumentStartEvent:
                self.documents += 1
                if self.documents > 1:
                    raise _Fatal(*_pos(event), "a mission file holds one YAML document; found a second (---)")
            elif etype in _END_EVENTS:
                frame = self.stack.pop()
                if not self.stack:
                    self.root = frame.obj
            elif etype not in _SKIPPED_EVENTS:
                self._node(event, etype)
        return self.root

    def _node(self, event: Any, etype: type) -> None:
        """A scalar, alias, mapping start or sequence start."""
        line, col = _pos(event)
        parent = self.stack[-1] if self.stack else None
        is_key = parent is not None and isinstance(parent.obj, dict) and parent.key is None
        path = _node_path(parent, is_key)
        if etype is yaml.AliasEvent:
            raise _Fatal(line, col, f"aliases (*{event.anchor}) are not allowed in mission files; "
                         "write the value out", path)
        if event.anchor is not None:
            raise _Fatal(line, col, f"anchors (&{event.anchor}) and aliases are not allowed in "
                         "mission files; write the value out", path)
        self.nodes += 1
        if self.nodes > MAX_NODES:
            raise _Fatal(line, col, f"more than {MAX_NODES} values: not a mission file")
        if is_key:
            assert parent is not None
            self._key(parent, event, etype, path, line, col)
            return
        positions = self.parsed.positions
        positions.values[path] = (line, col)
        if etype is yaml.ScalarEvent:
            positions.containers.discard(path)
            self._value(parent, event, path, line, col)
        else:
            positions.containers.add(path)
            self._container(parent, event, etype, path, line, col)

    def _key(self, parent: _Frame, event: Any, etype: type, path: PathT, line: int, col: int) -> None:
        parsed = self.parsed
        if etype is not yaml.ScalarEvent:
            raise _Fatal(line, col, "a key must be a plain name, not a mapping or a list", path)
        comma = _decimal_comma(parent, event, self.lines)
        if comma is not None:
            message, vpath, vpos = comma
            parsed.errors.append(ErrorItem(parsed.file, *vpos, _dotted(vpath), message))
            parsed.flagged.add(vpath)
            parent.key, parent.drop = "", True
            return
        key = _key_text(self.loader, event, line, col, path)
        if key in parent.obj:
            first = parsed.positions.keys.get((*parent.path, key), (0, 0))
            parsed.errors.append(ErrorItem(
                parsed.file, line, col, _dotted((*parent.path, key)),
                f"duplicate key '{key}' (first written at line {first[0]}); "
                "each key may appear once",
            ))
            parsed.flagged.add((*parent.path, key))
        parent.key = key
        parent.key_pos = (line, col)
        parsed.positions.keys[(*parent.path, key)] = (line, col)

    def _value(self, parent: _Frame | None, event: Any, path: PathT, line: int, col: int) -> None:
        value = _scalar(self.loader, event, self.parsed, path, line, col)
        if parent is None:
            self.root = value
            return
        _attach(parent, value)
        if parent.flow and isinstance(value, int) and _PLAIN_INT.match(event.value):
            end = event.end_mark
            parent.last_int = (event.value, path, (line, col), end.line, end.column)

    def _container(self, parent: _Frame | None, event: Any, etype: type, path: PathT, line: int,
                   col: int) -> None:
        """A mapping or a sequence starts."""
        if len(self.stack) >= MAX_DEPTH:
            raise _Fatal(line, col, f"nested more than {MAX_DEPTH} levels deep: not a mission file")
        mapping = etype is yaml.MappingStartEvent
        if event.tag not in (None, "!", _CORE + ("map" if mapping else "seq")):
            raise _Fatal(line, col, tag_message(event.tag), path)
        container: dict[str, Any] | list[Any] = {} if mapping else []
        if parent is not None:
            _attach(parent, container)
        self.stack.append(_Frame(container, path, bool(getattr(event, "flow_style", False))))


def _node_path(parent: _Frame | None, is_key: bool) -> PathT:
    """The path of the node an event starts: the parent's, with the list index or the key it is under."""
    if parent is None:
        return ()
    if isinstance(parent.obj, list):
        return (*parent.path, len(parent.obj))
    if is_key:
        return parent.path
    return (*parent.path, parent.key or "")


def _attach(parent: _Frame, value: Any) -> None:
    if isinstance(parent.obj, list):
        parent.obj.append(value)
    elif parent.drop:
        parent.drop, parent.key = False, None
    else:
        parent.obj[parent.key or ""] = value
        parent.key = None


def _key_text(loader: Any, event: Any, line: int, col: int, path: PathT) -> str:
    tag = event.tag
    if tag not in (None, "!") and tag not in _SCALAR_TAGS:
        raise _Fatal(line, col, tag_message(tag), path)
    if tag is None and event.implicit[0] and event.value == "<<":
        raise _Fatal(line, col, "merge keys (<<) are not allowed in mission files", path)
    return str(event.value)


def _scalar(loader: Any, event: Any, parsed: ParsedYaml, path: PathT, line: int, col: int) -> Any:
    """The value of a scalar; a YAML 1.1 surprise is recorded as an error (raw text kept) or a hint."""
    try:
        scalar = read_scalar(loader, event)
    except ScalarFatal as exc:
        raise _Fatal(line, col, str(exc), path) from None
    if scalar.error is not None:
        parsed.errors.append(ErrorItem(parsed.file, line, col, _dotted(path), scalar.error))
        parsed.flagged.add(path)
    elif scalar.hint is not None:
        parsed.hints[path] = scalar.hint
    return scalar.value
