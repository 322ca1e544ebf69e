"""Name lookup with "did you mean" suggestions, shared by every registry and override."""

from __future__ import annotations

import difflib
from collections.abc import Iterable

from airo_mission.errors import UnknownNameError

__all__ = ["suggest", "unknown_name"]


def suggest(name: str, known: Iterable[str]) -> str:
    """A `` (did you mean 'x'?)`` suffix, or an empty string when nothing is close."""
    close = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def unknown_name(kind: str, name: str, known: Iterable[str]) -> UnknownNameError:
    """The error for an unknown ``kind`` called ``name``: what came, what was expected."""
    known_list = sorted(known)
    return UnknownNameError(
        f"unknown {kind} '{name}'{suggest(name, known_list)}; known: {', '.join(known_list) or 'none'}"
    )
