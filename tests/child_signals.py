"""SIGINT dispositions for the children a test starts and signals.

A shell's background job (and so a test runner started as one) begins with
SIGINT ignored, and a child inherits that: a test that sends a child SIGINT
sets the child's disposition itself (``preexec_fn=default_sigint``), and a
test of the ignoring case sets that one (``preexec_fn=ignore_sigint``).
"""

from __future__ import annotations

import signal

__all__ = ["default_sigint", "ignore_sigint"]


def default_sigint() -> None:
    """In the child before exec: SIGINT at its default, so Python turns it into KeyboardInterrupt."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def ignore_sigint() -> None:
    """In the child before exec: SIGINT ignored, as in a background job."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
