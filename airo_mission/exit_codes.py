"""The exit codes of every ``airo-mission`` command, in one place.

Scripts depend on them (README, DESIGN.md "Command line"); a run's result
maps to one (:func:`for_result`), and so does the way a run was stopped.
"""

from __future__ import annotations

import enum

__all__ = ["ExitCode", "for_result", "for_stop"]


class ExitCode(enum.IntEnum):
    OK = 0
    #: the mission failed or aborted
    FAILED = 1
    #: invalid input: files, arguments, a run directory that cannot be used
    INVALID = 2
    #: the robot faulted (or a run could not record)
    FAULT = 3
    #: stopped by SIGINT (Ctrl-C): 128 + 2
    SIGINT = 130
    #: a run that ended without a final state (process killed): 128 + SIGKILL
    KILLED = 137
    #: stdout closed under us (``… | head``): 128 + SIGPIPE
    BROKEN_PIPE = 141
    #: stopped by SIGTERM: 128 + 15
    SIGTERM = 143


_BY_RESULT = {"completed": ExitCode.OK, "aborted": ExitCode.FAILED, "faulted": ExitCode.FAULT}
_BY_STOP = {"sigint": ExitCode.SIGINT, "sigterm": ExitCode.SIGTERM}


def for_result(result: str) -> ExitCode:
    """The exit code of a run that ended ``completed``, ``aborted`` or ``faulted``."""
    return _BY_RESULT.get(result, ExitCode.FAILED)


def for_stop(kind: str) -> ExitCode:
    """The exit code of a run ``interrupted`` by ``sigint`` or ``sigterm`` (SIGINT when unknown)."""
    return _BY_STOP.get(kind, ExitCode.SIGINT)
