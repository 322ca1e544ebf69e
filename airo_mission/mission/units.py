"""Messages for numbers written with a unit or a decimal comma (``25cm``, ``0,3``, ``35°``).

Field names carry their unit (``distance_m``, ``omega_rad_s``), so a value
written as text with a unit can be converted for the inspector: the message
says the field's unit and gives the number to write (``25cm`` in
``distance_m`` → "write 0.25"). Nothing is converted silently; the file
stays invalid until it says what it means.
"""

from __future__ import annotations

import math
import re

__all__ = ["field_unit", "number_advice", "range_advice", "fmt"]

# Field-name suffix → (quantity, how the unit is said). Longest suffixes first.
_FIELD_SUFFIXES: tuple[tuple[str, str, str], ...] = (
    ("_rad_s", "angular speed", "radians per second"),
    ("_deg_per_s", "drift", "degrees per second"),
    ("_m_per_m", "ratio", "metres per metre"),
    ("_nm_per_deg", "stiffness", "newton-metres per degree"),
    ("_mps", "speed", "metres per second"),
    ("_nm", "torque", "newton-metres"),
    ("_hz", "frequency", "hertz"),
    ("_deg", "angle", "degrees"),
    ("_m", "length", "metres"),
    ("_s", "time", "seconds"),
)

_DEG_PER_RAD = 180.0 / math.pi

# Written unit → (quantity, factor to the field's unit).
_UNITS: dict[str, tuple[str, float]] = {
    "mm": ("length", 0.001), "cm": ("length", 0.01), "dm": ("length", 0.1), "m": ("length", 1.0),
    "km": ("length", 1000.0), "in": ("length", 0.0254), "inch": ("length", 0.0254),
    "ft": ("length", 0.3048), "metres": ("length", 1.0), "meters": ("length", 1.0),
    "m/s": ("speed", 1.0), "mps": ("speed", 1.0), "mm/s": ("speed", 0.001), "cm/s": ("speed", 0.01),
    "m/min": ("speed", 1 / 60),
    "s": ("time", 1.0), "sec": ("time", 1.0), "ms": ("time", 0.001), "min": ("time", 60.0),
    "h": ("time", 3600.0),
    "deg": ("angle", 1.0), "°": ("angle", 1.0), "degrees": ("angle", 1.0), "rad": ("angle", _DEG_PER_RAD),
    "rad/s": ("angular speed", 1.0), "deg/s": ("angular speed", 1 / _DEG_PER_RAD),
    "°/s": ("angular speed", 1 / _DEG_PER_RAD), "rpm": ("angular speed", 2 * math.pi / 60),
    "nm": ("torque", 1.0), "n·m": ("torque", 1.0), "n.m": ("torque", 1.0), "n*m": ("torque", 1.0),
    "mnm": ("torque", 0.001),
    "hz": ("frequency", 1.0), "khz": ("frequency", 1000.0),
}

_NUMBER_UNIT = re.compile(r"\s*([-+]?(?:[0-9]+(?:[.,][0-9]*)?|[.,][0-9]+))\s*(\S.*?)?\s*$")


def fmt(x: float) -> str:
    """A number as an inspector would write it (up to 6 significant digits)."""
    return f"{x:.6g}"


def field_unit(field: str) -> tuple[str, str] | None:
    """(quantity, unit in words) of a field by its name's suffix, or None."""
    for suffix, quantity, words in _FIELD_SUFFIXES:
        if field.endswith(suffix):
            return quantity, words
    return None


def number_advice(field: str, raw: str) -> str | None:
    """How to write text ``raw`` given for the number field ``field``, or None if not a number-with-unit.

    >>> number_advice("distance_m", "25cm")
    "'25cm' is not a number: distance_m is in metres; write 0.25 for 25 cm"
    """
    try:
        float(raw)
        return None  # a YAML 1.1 reading (1e3): its own hint explains it
    except ValueError:
        pass
    match = _NUMBER_UNIT.fullmatch(raw)
    if match is None:
        return None
    number_text, unit_text = match.group(1), match.group(2)
    comma = "," in number_text
    number = float(number_text.replace(",", "."))
    fixed = fmt(number)
    comma_note = " (a decimal point, not a comma)" if comma else ""
    unit = field_unit(field)
    if not unit_text:
        if not comma:  # pragma: no cover - float() took it
            return None
        return f"'{raw}' is not a number: write {fixed}{comma_note}"
    head = f"'{raw}' is not a number"
    if unit is None:
        return f"{head}: write the number alone ({fixed}), without a unit{comma_note}"
    quantity, words = unit
    written = _UNITS.get(unit_text.lower().replace(" ", ""))
    if written is None:
        return f"{head}: {field} is in {words}; write the number alone, without a unit"
    kind, factor = written
    if not quantity.startswith(kind):
        return (f"{head}: {field} is in {words} and {unit_text} is not a unit of {quantity}; "
                f"write a plain number in {words}")
    if math.isclose(factor, 1.0):
        return f"{head}: the unit is in the field name ({field} is in {words}); write {fixed}{comma_note}"
    return f"{head}: {field} is in {words}; write {number * factor:.4g} for {fixed} {unit_text}{comma_note}"


def range_advice(field: str, value: float, limit: float | None) -> str | None:
    """A hint when a value over its upper ``limit`` is surely in the wrong unit.

    ``omega_rad_s: 90`` looks like degrees per second; ``inner_diameter_m: 104``
    like millimetres; a speed over the robot's maximum like cm/s or mm/s.
    """
    if field.endswith("_rad_s") and 10.0 < value <= 720.0:
        return (f"{field} is in radians per second: {fmt(value)} looks like degrees per second, "
                f"which is {value / _DEG_PER_RAD:.3g} rad/s")
    if limit is None or value < 10 * limit:
        return None  # only an order of magnitude over the limit is surely a unit slip
    # (field suffix, unit in words, symbol, the smaller units a slip of the hand writes)
    for suffix, words, symbol, smaller in (("_m", "metres", "m", ((1000.0, "millimetres"),)),
                                           ("_mps", "metres per second", "m/s",
                                            ((100.0, "centimetres per second"), (1000.0, "millimetres per second")))):
        if not field.endswith(suffix):
            continue
        for factor, unit in smaller:
            if value / factor <= limit:
                return f"{field} is in {words}: {fmt(value)} looks like {unit}, which is {fmt(value / factor)} {symbol}"
    return None
