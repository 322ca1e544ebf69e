"""The operator command set: one typed set for every channel, a thread-safe queue, and when each is safe.

Commands (DESIGN.md "Operator commands"): ``hold``, ``resume``, ``abort``,
``brake``, ``switch``, ``retry``, ``skip``, ``jog`` (``distance_m``), ``note``
(``text``). Any channel (the live view's keys, an operator script, the web
console, ``session.command``) builds an :class:`OperatorCommand` with
:func:`parse_command` and puts it on the session's :class:`CommandQueue`;
the runner takes the queue once per tick, after the frame's safety checks,
decides each with :func:`refusal` (None: accepted) and records an
``operator_command`` event with its source, whatever the decision. A caller
that wants the decision waits on the :class:`~concurrent.futures.Future`
``put`` returns.

When each command is refused (the reasons are the strings below):

- nothing is accepted before the mission's first tick or after its end;
- ``hold``, ``abort``, ``retry``, ``skip`` and ``switch`` inside a step as
  the step's phase declares (engine/preemption.py, ``StepSpec.preempt``):
  refused with the physical reason there (``hold`` in a T-branch traverse:
  the joint is following the cosine trajectory across the junction; ``switch``
  outside a T-branch approach, or at a tee passed straight), or accepted to
  take effect when the phase has finished (``retry``, ``abort``, ``skip`` in
  the traverse: backing out with the head in the side opening over-torques
  the joint); one such waiting command at a time;
- ``hold`` while held; ``resume`` only while held (and not mid-jog);
- ``retry`` also needs attempts left; ``skip`` a step kind the mission lists
  in ``operator.allow_skip``; ``switch``, ``retry`` and ``skip`` not while held;
- ``jog`` only while held, at most :data:`MAX_JOG_M` at a time, never behind
  the pipe's entry;
- ``abort`` not while already returning to the entry (``brake`` stops now);
- ``brake`` and ``note`` are always accepted while the run is going.
"""

from __future__ import annotations

import math
import queue
import threading
from concurrent.futures import Future
from dataclasses import dataclass, field
from typing import Any

from airo_mission.engine.preemption import Preempt
from airo_mission.errors import ConfigError

__all__ = [
    "COMMANDS",
    "MAX_JOG_M",
    "MAX_NOTE_CHARS",
    "OperatorCommand",
    "CommandResult",
    "CommandQueue",
    "OperatorView",
    "parse_command",
    "refusal",
    "availability",
]

COMMANDS = ("hold", "resume", "abort", "brake", "switch", "retry", "skip", "jog", "note")
#: The longest single jog; a longer move is a mission step, not a nudge.
MAX_JOG_M = 0.5
MAX_NOTE_CHARS = 500


@dataclass(frozen=True)
class CommandResult:
    """How the runner decided a command: accepted, or refused with the reason."""

    accepted: bool
    reason: str = ""


@dataclass(frozen=True)
class OperatorCommand:
    """One operator command: its name, checked arguments, and where it came from."""

    name: str
    args: dict[str, Any] = field(default_factory=dict)
    source: str = "api"

    def record(self) -> dict[str, Any]:
        return {"command": self.name, "args": dict(self.args), "source": self.source}


def parse_command(name: Any, args: Any = None, source: str = "api") -> OperatorCommand:
    """A checked command; ConfigError (one line, exit 2 on the command line) for anything else."""
    if not isinstance(name, str) or name not in COMMANDS:
        raise ConfigError(f"unknown operator command {name!r}; one of {', '.join(COMMANDS)}")
    args = {} if args is None else args
    if not isinstance(args, dict):
        raise ConfigError(f"operator command '{name}': args must be a mapping, got {type(args).__name__}")
    allowed = {"jog": {"distance_m"}, "note": {"text"}}.get(name, set())
    extra = sorted(set(args) - allowed)
    if extra:
        raise ConfigError(
            f"operator command '{name}': unknown argument(s) {', '.join(map(str, extra))}"
            + (f"; it takes {', '.join(sorted(allowed))}" if allowed else "; it takes none")
        )
    if name == "jog":
        args = _jog_args(args)
    if name == "note":
        args = _note_args(args)
    if not isinstance(source, str) or not source:
        raise ConfigError("an operator command needs a source (keyboard, script, console, api)")
    return OperatorCommand(name, dict(args), source)


def _jog_args(args: dict[str, Any]) -> dict[str, Any]:
    d = args.get("distance_m")
    if isinstance(d, bool) or not isinstance(d, int | float) or not math.isfinite(d) or d == 0:
        raise ConfigError(f"jog: distance_m must be a non-zero number of metres (±), got {d!r}")
    if abs(d) > MAX_JOG_M:
        raise ConfigError(f"jog: distance_m {d} m is over the {MAX_JOG_M} m a jog may move")
    return {"distance_m": float(d)}


def _note_args(args: dict[str, Any]) -> dict[str, Any]:
    text = args.get("text")
    if not isinstance(text, str) or not text.strip():
        raise ConfigError("note: text must be a non-empty string")
    if len(text) > MAX_NOTE_CHARS:
        raise ConfigError(f"note: text is {len(text)} characters, at most {MAX_NOTE_CHARS}")
    return {"text": text}


class CommandQueue:
    """Commands from any thread, taken by the runner once per tick (in order).

    At the run's end the runner closes the queue and decides (refuses and
    records) whatever is still in it, before ``run_ended``; a command put after
    that gets a future already refused with "the run has ended" (there is no
    run left to record it in).
    """

    def __init__(self) -> None:
        self._q: queue.SimpleQueue[tuple[OperatorCommand, Future[CommandResult]]] = queue.SimpleQueue()
        self._lock = threading.Lock()
        self._closed = False
        #: set after a put, cleared by drain: the tick reads a plain attribute, no call
        self.pending = False

    def put(self, command: OperatorCommand) -> Future[CommandResult]:
        future: Future[CommandResult] = Future()
        with self._lock:
            if self._closed:
                future.set_result(CommandResult(False, "the run has ended"))
                return future
            self._q.put((command, future))
            self.pending = True
        return future

    def __bool__(self) -> bool:
        """True while a command waits (for callers; the tick reads :attr:`pending`)."""
        return not self._q.empty()

    def __deepcopy__(self, memo: dict[int, Any]) -> CommandQueue:
        """A copy of a run (the property tests fork runs) gets its own empty queue."""
        return CommandQueue()

    def drain(self) -> list[tuple[OperatorCommand, Future[CommandResult]]]:
        self.pending = False  # before taking: a put racing with this drain sets it again
        out = []
        while True:
            try:
                out.append(self._q.get_nowait())
            except queue.Empty:
                return out

    def close(self) -> list[tuple[OperatorCommand, Future[CommandResult]]]:
        """No more commands: what was still queued (to be decided), every later put refused at once."""
        with self._lock:
            self._closed = True
            return self.drain()


@dataclass(frozen=True)
class OperatorView:
    """What the decision needs to know about the run at this tick (built by the runner)."""

    running: bool
    held: bool
    jogging: bool
    machine_state: str
    step_kind: str | None
    phase: str | None
    #: hold/abort/retry/skip/switch → what it does in the active node's phase (its declaration)
    preempt: dict[str, Preempt]
    can_retry: bool
    allow_skip: frozenset[str]
    distance_m: float
    entry_odometry_m: float
    #: the command waiting for its phase's end (None: none)
    pending: str | None = None


def refusal(command: OperatorCommand, v: OperatorView) -> str | None:
    """Why ``command`` is not safe now (None: it is accepted). See the module docstring."""
    name = command.name
    if not v.running:
        return "the run is not going (not started yet, or ended)"
    if name in ("brake", "note"):
        return None
    if name in ("resume", "jog"):
        return _held_refusal(command, v)
    if name == "hold" and v.held:
        return "already held"
    if name == "abort" and v.machine_state == "aborting":
        return "already returning to the entry; brake stops now"
    if v.step_kind is None:
        return None if name in ("hold", "abort") else f"{name} works inside a mission step"
    return _step_refusal(name, v)


def _step_refusal(name: str, v: OperatorView) -> str | None:
    """``hold``/``abort``/``retry``/``skip``/``switch`` inside a step: its phase's declaration first."""
    how = v.preempt.get(name)
    if how is not None and how.refused:
        return how.why
    if v.pending is not None and name in ("abort", "retry", "skip", "switch"):
        return f"a {v.pending} is waiting for the {v.phase or 'step'} to end"
    if v.held and name not in ("abort", "hold"):
        return f"{name} while held: resume first (or abort/brake)"
    if name == "retry" and not v.can_retry:
        return "no attempts left: abort, or let the attempt run"
    if name == "skip" and v.step_kind not in v.allow_skip:
        allowed = ", ".join(sorted(v.allow_skip)) or "none"
        return f"the mission does not allow skipping a {v.step_kind} step (operator.allow_skip: {allowed})"
    return None


def _held_refusal(command: OperatorCommand, v: OperatorView) -> str | None:
    """``resume`` and ``jog``: only while held."""
    if command.name == "resume":
        if not v.held:
            return "not held"
        return "a jog is still moving; wait for it to end" if v.jogging else None
    if not v.held:
        return "jog only while held (hold first)"
    if v.jogging:
        return "a jog is still moving"
    if v.distance_m + command.args["distance_m"] < v.entry_odometry_m - 1e-9:
        return f"that would leave the pipe: the entry is at {v.entry_odometry_m:.3f} m, the robot at {v.distance_m:.3f} m"
    return None


def availability(v: OperatorView) -> dict[str, str | None]:
    """Every command's refusal reason now (None: allowed), for a live view's key help or a console."""
    probe: dict[str, dict[str, Any]] = {"jog": {"distance_m": 0.01}, "note": {"text": "x"}}
    return {name: refusal(OperatorCommand(name, probe.get(name, {})), v) for name in COMMANDS}
