"""One YAML scalar to a plain value, with YAML 1.1 surprises turned into errors or hints.

PyYAML resolves YAML 1.1: ``012`` is octal 10, ``1:30`` base-60 90, ``0b11``
binary 3, ``1_000`` is 1000, ``no`` is false and ``1e3`` is text. Mission
files take numbers in plain decimal only, whether the tag is implicit or
written out: an explicit tag (``!!int 012``, ``!!float 0:1.6``) is no way
around the check, because the tag only chooses the type and the text is
still read by YAML 1.1's rules. Split from :mod:`.safe_yaml`, which walks
the event stream.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

import yaml

__all__ = ["CORE", "SCALAR_TAGS", "ScalarFatal", "Scalar", "read_scalar", "tag_message"]

CORE = "tag:yaml.org,2002:"
SCALAR_TAGS = {CORE + t for t in ("str", "int", "float", "bool", "null")}
# Implicit tags that YAML 1.1 resolves but mission files read as plain text.
_AS_TEXT = {CORE + "timestamp", CORE + "value", CORE + "merge"}
_DECIMAL_INT = re.compile(r"[-+]?(0|[1-9][0-9]*)$")
_DECIMAL_FLOAT = re.compile(r"[-+]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][-+]?[0-9]+)?$")
_SPECIAL_FLOAT = re.compile(r"[-+]?\.(inf|Inf|INF)$|\.(nan|NaN|NAN)$")
_YAML11_BOOL_WORDS = {"yes", "no", "on", "off"}
_NULL_WORDS = {"", "~", "null", "Null", "NULL"}


class ScalarFatal(Exception):
    """The scalar cannot be part of a mission file at all (a tag that builds objects)."""


@dataclass
class Scalar:
    """A scalar's value, with an error (the raw text is kept, the path flagged) or a hint."""

    value: Any
    error: str | None = None
    hint: tuple[str, str] | None = None


def tag_message(tag: str) -> str:
    shown = "!!" + tag[len(CORE):] if tag.startswith(CORE) else tag
    return (
        f"tag '{shown}' is not allowed in mission files: only plain values, lists and mappings "
        "(tags that build objects are refused)"
    )


def _non_decimal(raw: str, tag: str) -> str | None:
    """What YAML 1.1 makes of a number that is not plain decimal (None when it is)."""
    text = raw.lstrip("+-")
    is_int = tag == CORE + "int"
    if (_DECIMAL_INT if is_int else _DECIMAL_FLOAT).match(raw):
        return None
    if not is_int and _SPECIAL_FLOAT.match(raw):
        return None  # .inf / .nan: the schema refuses them with its own message
    if ":" in text:
        return "base-60 number"
    if text[:2] in ("0x", "0X"):
        return "hexadecimal number"
    if text[:2] in ("0b", "0B"):
        return "binary number"
    if is_int and text.startswith("0") and "_" not in text:
        return "octal number"
    return "number"


def read_scalar(loader: Any, event: Any) -> Scalar:
    """The plain value of one scalar event; :class:`ScalarFatal` for a forbidden tag."""
    raw: str = event.value
    tag = event.tag
    explicit = tag not in (None, "!")
    plain = bool(event.implicit[0]) and not explicit
    if not explicit:
        tag = loader.resolve(yaml.ScalarNode, raw, event.implicit)
    if tag in _AS_TEXT and not explicit:
        tag = CORE + "str"
    if tag not in SCALAR_TAGS:
        raise ScalarFatal(tag_message(tag))
    if tag == CORE + "str":
        return _text(raw, plain)
    refused = _explicit_refusal(raw, tag) if explicit else None
    if refused is not None:
        return refused
    value = _construct(loader, event, raw, tag)
    if tag in (CORE + "int", CORE + "float"):
        kind = _non_decimal(raw, tag)
        if kind is not None:
            return Scalar(raw, error=_non_decimal_message(raw, tag, kind, value, explicit))
    if not plain:
        return Scalar(value)
    return Scalar(value, hint=_plain_hint(raw, tag, value))


def _text(raw: str, plain: bool) -> Scalar:
    """A string; a hint when an unquoted one looks like a number YAML 1.1 did not read as one."""
    if plain and _looks_numeric(raw):
        return Scalar(raw, hint=("number",
            f"YAML 1.1 reads {raw} as text, not a number: write it with a decimal point and a "
            f"signed exponent (e.g. {_float_hint(raw)}) or as a plain number"))
    return Scalar(raw)


def _explicit_refusal(raw: str, tag: str) -> Scalar | None:
    """An explicit !!bool / !!null whose text YAML 1.1 stretches (``!!bool yes``, ``!!null x``)."""
    if tag == CORE + "bool" and raw.lower() not in ("true", "false"):
        return Scalar(raw, error=f"!!bool {raw}: only true and false are booleans in mission "
                      "files; write true or false without the tag")
    if tag == CORE + "null" and raw not in _NULL_WORDS:
        return Scalar(raw, error=f"!!null {raw}: write nothing, ~ or null for no value")
    return None


def _construct(loader: Any, event: Any, raw: str, tag: str) -> Any:
    """The value PyYAML builds for a null, bool, int or float scalar; ScalarFatal when it cannot."""
    node = yaml.ScalarNode(tag, raw, event.start_mark, event.end_mark, event.style)
    try:
        if tag == CORE + "null":
            return None
        if tag == CORE + "bool":
            return loader.construct_yaml_bool(node)
        if tag == CORE + "int":
            return loader.construct_yaml_int(node)
        return loader.construct_yaml_float(node)
    except (ValueError, KeyError, IndexError, OverflowError, yaml.YAMLError):  # "!!float" with no text
        raise ScalarFatal(f"'{raw}' cannot be read as !!{tag[len(CORE):]}") from None


def _non_decimal_message(raw: str, tag: str, kind: str, value: Any, explicit: bool) -> str:
    if explicit:
        return (f"!!{tag[len(CORE):]} {raw}: YAML 1.1 reads it as the {kind} {value!r}; numbers in "
                f"mission files are plain decimals: write {value!r} without the tag if you "
                f"mean that number, or '{raw}' in quotes for text")
    return (f"YAML 1.1 reads {raw} as the {kind} {value!r}: write {value!r} if you mean "
            f"that number, or '{raw}' in quotes for text")


def _plain_hint(raw: str, tag: str, value: Any) -> tuple[str, str]:
    """What an unquoted non-text scalar was read as, for a field that wanted text."""
    if tag == CORE + "bool":
        if raw.lower() in _YAML11_BOOL_WORDS:
            return ("text", f"YAML 1.1 reads {raw} as the boolean "
                    f"{str(value).lower()}; write '{raw}' in quotes if you mean the text")
        return ("text", f"{raw} is read as a boolean; write '{raw}' in quotes")
    if tag == CORE + "null":
        return ("any", "the value is empty: YAML reads nothing, ~ and null as no value")
    return ("text", f"{raw} is read as a number; write '{raw}' in quotes for text")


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
