"""Where a value sits in its file, and pydantic errors turned into positioned messages.

A pydantic error has a ``loc`` such as ``('steps', 0, 'straight', 'straight',
'distance_m')``: the step union adds its tag, which is not in the YAML. The loc
is walked down the plain data the loader built; parts that are not in the
data are discriminator tags and are skipped, and the rest is the path shown to
the inspector (``steps.0.straight.distance_m``) with the line and column of the
key or value (for a missing field: of the mapping that lacks it).
"""

from __future__ import annotations

import typing
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel, ValidationError

from airo_mission.errors import ErrorItem
from airo_mission.mission.units import number_advice, range_advice
from airo_mission.names import suggest

__all__ = ["PathT", "PositionMap", "locate", "dotted", "pydantic_errors", "allowed_fields"]

PathT = tuple[str | int, ...]
_UNSET: Any = object()


@dataclass
class PositionMap:
    """1-based (line, column) of each key (``keys``) and value (``values``) by data path.

    The one position map of a file: the YAML reader fills it in its one pass
    (mission/safe_yaml.py), every check asks it where to point, and whether a
    key was written at all, without reading the data again.
    """

    keys: dict[PathT, tuple[int, int]] = field(default_factory=dict)
    values: dict[PathT, tuple[int, int]] = field(default_factory=dict)
    #: paths whose value is a mapping or a list (the last one written, as in the data)
    containers: set[PathT] = field(default_factory=set)

    def of_key(self, path: PathT) -> tuple[int, int]:
        """The key's position, else the value's, else the nearest enclosing one's."""
        while True:
            if path in self.keys:
                return self.keys[path]
            if path in self.values:
                return self.values[path]
            if not path:
                return (1, 1)
            path = path[:-1]

    def of_value(self, path: PathT) -> tuple[int, int]:
        """The value's position (the key's if the value has none)."""
        if path in self.values:
            return self.values[path]
        return self.of_key(path)

    def best(self, path: PathT, value: Any = _UNSET) -> tuple[int, int]:
        """A scalar's own position; for a mapping or list, its key's (the line one reads).

        Without ``value``, the map itself knows which paths hold a mapping or a list.
        """
        container = path in self.containers if value is _UNSET else isinstance(value, dict | list)
        if container:
            return self.of_key(path)
        return self.of_value(path)

    def written(self, path: PathT) -> bool:
        """Whether the file itself gives the key at ``path`` (not a default)."""
        return path in self.keys


def dotted(path: Iterable[str | int]) -> str:
    return ".".join(str(p) for p in path)


_MISSING = object()


def locate(data: Any, loc: Sequence[str | int]) -> tuple[PathT, PathT, Any]:
    """(path found in the data, tail not in it, value at the found path) for a pydantic loc."""
    path: list[str | int] = []
    cur = data
    after_index = False
    prev: str | int | None = None
    parts = list(loc)
    i = 0
    while i < len(parts):
        part = parts[i]
        i += 1
        if isinstance(cur, list) and isinstance(part, int) and 0 <= part < len(cur):
            path.append(part)
            cur = cur[part]
            after_index, prev = True, part
            continue
        part = _data_key(part)
        if isinstance(cur, dict) and isinstance(part, str) and part in cur:
            if after_index and _repeats_tag(parts, i, cur, part):
                i += 1
            path.append(part)
            cur = cur[part]
            after_index, prev = False, part
            continue
        if i < len(parts) or part == "plugin":
            # Not in the data and not last: a union tag (skip it).
            after_index = after_index and part != prev
            continue
        return tuple(path), (part,), cur
    return tuple(path), (), cur


def _has(value: Any, key: str) -> bool:
    return isinstance(value, dict) and key in value


def _data_key(part: str | int) -> str | int:
    """The YAML key of a loc part: pydantic names the ``return`` step's field ``return_``
    (``return`` is a Python keyword), the file writes ``return``."""
    if isinstance(part, str) and part == "return_":
        return "return"
    return part


def _repeats_tag(parts: Sequence[str | int], next_index: int, cur: dict[str, Any], part: str) -> bool:
    """Whether ``part`` is a tagged union's tag that the loc repeats: ("straight", "straight").

    The first one is the tag (skipped), the second the key in the data; unless the
    value under ``part`` itself has a key ``part``, in which case both are data.
    Kept apart from ``locate`` so its walk stays readable (complexity <= 15).
    """
    return next_index < len(parts) and parts[next_index] == part and not _has(cur[part], part)


# ---------------------------------------------------------------- model fields


def _unwrap(annotation: Any) -> list[Any]:
    """The concrete alternatives inside Annotated / Union / Optional."""
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _unwrap(typing.get_args(annotation)[0])
    if origin is typing.Union or str(origin) == "<class 'types.UnionType'>":
        out: list[Any] = []
        for arg in typing.get_args(annotation):
            out.extend(_unwrap(arg))
        return out
    return [annotation]


def _field_names(model: type[BaseModel]) -> dict[str, str]:
    """Shown name (alias if any) → attribute name."""
    return {(f.alias or name): name for name, f in model.model_fields.items()}


def allowed_fields(root: type[BaseModel], path: PathT) -> list[str] | None:
    """Field names the model at data ``path`` accepts (None when it is not a model)."""
    candidates: list[Any] = [root]
    for part in path:
        candidates = [inner for cand in candidates for alt in _unwrap(cand) for inner in _step_into(alt, part)]
        if not candidates:
            return None
    for cand in candidates:
        for alt in _unwrap(cand):
            if _is_model(alt) and alt.model_config.get("extra") == "forbid":
                return list(_field_names(alt))
    return None


def _is_model(annotation: Any) -> bool:
    """Whether an annotation is a pydantic model class (not a list, dict or scalar type)."""
    return isinstance(annotation, type) and issubclass(annotation, BaseModel)


def _step_into(alt: Any, part: str | int) -> list[Any]:
    """The annotations one loc ``part`` below the concrete annotation ``alt`` (none, or one).

    An index goes into a list or tuple, a name into a model's field (by its shown
    name) or a dict's values. Split from ``allowed_fields`` for its complexity.
    """
    origin = typing.get_origin(alt)
    args = typing.get_args(alt)
    if isinstance(part, int):
        if origin in (list, tuple) and args:
            return [args[0]]
    elif _is_model(alt):
        names = _field_names(alt)
        if part in names:
            return [alt.model_fields[names[part]].annotation]
    elif origin is dict and len(args) == 2:
        return [args[1]]
    return []


# ---------------------------------------------------------------- messages


def _show(value: Any) -> str:
    if isinstance(value, str):
        text = value if len(value) <= 40 else value[:37] + "..."
        return f"'{text}'"
    if isinstance(value, bool):
        return str(value).lower()
    if value is None:
        return "nothing"
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    return repr(value)


_GOT_TYPES = {
    "float_type", "int_type", "string_type", "bool_type", "literal_error", "int_from_float",
    "greater_than", "greater_than_equal", "less_than", "less_than_equal", "finite_number",
    "dict_type", "list_type", "model_type", "model_attributes_type", "string_too_short",
    "string_too_long", "too_short", "too_long", "enum", "int_parsing", "float_parsing",
}


_WANTS_TEXT = {"string_type", "literal_error", "enum"}
_WANTS_NUMBER = {"float_type", "int_type", "float_parsing", "int_parsing"}


def _message(err: dict[str, Any], value: Any, root: type[BaseModel] | None, parent: PathT) -> str:
    """The inspector's one-line message for one pydantic error (checked in this order)."""
    etype = err["type"]
    msg = str(err["msg"])
    if etype == "missing":
        return f"required field '{err['loc'][-1]}' is missing"
    if etype == "extra_forbidden":
        return _unknown_field(str(err["loc"][-1]), root, parent)
    advice = _unit_advice(err, msg, value, parent)
    if advice is not None:
        return advice
    return _reworded(etype, msg, value)


def _unknown_field(name: str, root: type[BaseModel] | None, parent: PathT) -> str:
    """An extra key: the nearest allowed name and the whole list, when the model is known.

    Split from ``_message`` for its complexity.
    """
    allowed = allowed_fields(root, parent) if root is not None else None
    if allowed:
        return f"unknown field '{name}'{suggest(name, allowed)}; allowed: {', '.join(allowed)}"
    return f"unknown field '{name}'"


def _unit_advice(err: dict[str, Any], msg: str, value: Any, parent: PathT) -> str | None:
    """A message about the value's unit (mission/units.py), or None to word the error as usual.

    A number written as text ("5 mm") gets the field's unit advice; a number over
    its ``le`` bound gets the range hint (e.g. millimetres given for metres).
    Split from ``_message`` for its complexity.
    """
    etype = err["type"]
    field_name = next((str(p) for p in reversed(parent) if isinstance(p, str)), "")
    if etype in _WANTS_NUMBER and isinstance(value, str):
        advice = number_advice(field_name, value)
        if advice is not None:
            return advice
    if etype == "less_than_equal" and isinstance(value, int | float) and parent and parent[-1] == field_name:
        limit = (err.get("ctx") or {}).get("le")
        hint = range_advice(field_name, float(value), float(limit) if isinstance(limit, int | float) else None)
        if hint is not None:
            return f"{msg}, got {_show(value)} ({hint})"
    return None


def _reworded(etype: str, msg: str, value: Any) -> str:
    """Pydantic's own message in the inspector's words, with the value it got where that helps.

    Split from ``_message`` for its complexity.
    """
    if etype in ("model_type", "dict_type", "model_attributes_type"):
        msg = "expected a mapping (name: value pairs)"
    elif etype == "finite_number":
        msg = "must be a finite number (not .nan or .inf)"
    elif etype in ("value_error", "assertion_error") and msg.startswith(("Value error, ", "Assertion")):
        msg = msg.split(", ", 1)[1] if ", " in msg else msg
        if "exactly one" in msg and isinstance(value, dict) and len(value) > 1:
            msg = f"{msg}; got {', '.join(map(str, value))}"
        return msg
    elif etype in ("step_kind", "segment_kind"):
        if isinstance(value, dict) and value:
            return f"{msg}; got keys {', '.join(map(str, value))}"
        return f"{msg}; got {_show(value)}"
    if etype in _GOT_TYPES:
        msg = f"{msg}, got {_show(value)}"
    return msg


def pydantic_errors(
    exc: ValidationError,
    data: Any,
    positions: PositionMap,
    file: str,
    *,
    prefix: PathT = (),
    root: type[BaseModel] | None = None,
    hints: dict[PathT, tuple[str, str]] | None = None,
    skip: set[PathT] | None = None,
) -> list[ErrorItem]:
    """Positioned error items for ``exc``, raised validating ``data`` found at ``prefix``."""
    out: list[ErrorItem] = []
    seen: set[tuple[str, str]] = set()
    for err in exc.errors(include_url=False):
        found, tail, value = locate(data, err["loc"])
        path = (*prefix, *found)
        if skip and path in skip:
            continue
        if tail:  # missing field: the mapping that lacks it
            line, col = positions.of_key(path)
        elif err["type"] == "extra_forbidden":
            line, col = positions.of_key(path)
        else:
            line, col = positions.best(path, value)
        parent = found[:-1] if err["type"] == "extra_forbidden" else found
        msg = _with_hint(_message(dict(err), value, root, parent), err["type"], (hints or {}).get(path))
        shown = dotted((*path, *tail))
        if (shown, msg) in seen:
            continue
        seen.add((shown, msg))
        out.append(ErrorItem(file, line, col, shown, msg))
    return out


def _with_hint(msg: str, etype: str, kind_hint: tuple[str, str] | None) -> str:
    """``msg`` with the field's hint in parentheses when the hint's kind fits the error.

    A hint of kind "any" fits every error but a missing or extra key, "text" a
    wrong text or choice, "number" a wrong number. Split from ``pydantic_errors``
    for its complexity.
    """
    kind, hint = kind_hint or ("", "")
    if hint and (kind == "any" and etype not in ("missing", "extra_forbidden")
                 or kind == "text" and etype in _WANTS_TEXT
                 or kind == "number" and etype in _WANTS_NUMBER):
        return f"{msg} ({hint})"
    return msg
