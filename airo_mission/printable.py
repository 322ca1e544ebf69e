"""Text from files made safe to print on a terminal: the terminal rule of :mod:`airo_mission.escaping`.

Kept as its own import path for the modules that have always used it; the
rule itself (control and format characters written as Python escapes) lives
with the other formats' rules in ``airo_mission/escaping.py``.
"""

from __future__ import annotations

from airo_mission.escaping import printable

__all__ = ["printable"]
