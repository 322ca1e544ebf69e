"""The ``airo-mission`` command: parsing, exit codes, printing.

Each sub-command lives in its own module under :mod:`airo_mission.commands`
with ``register(subparsers)``, which adds its parser and sets ``func`` to a
callable ``(args) -> int``. Logic belongs in the packages; this module only
turns the project's own errors into messages and exit codes, so bad input
never shows a traceback.
"""

from __future__ import annotations

import argparse
import errno
import importlib
import os
import sys
from collections.abc import Sequence
from typing import Any

from airo_mission.errors import AiroMissionError, MissionFileError
from airo_mission.exit_codes import ExitCode
from airo_mission.printable import printable

__all__ = ["main", "build_parser", "describe_os_error", "EXIT_OK", "EXIT_FAILED", "EXIT_INVALID", "EXIT_FAULT",
           "EXIT_BROKEN_PIPE"]

# the one definition is airo_mission/exit_codes.py; these names stay for scripts that import them
EXIT_OK = ExitCode.OK
EXIT_FAILED = ExitCode.FAILED  # mission failed or aborted
EXIT_INVALID = ExitCode.INVALID  # invalid input (files, arguments)
EXIT_FAULT = ExitCode.FAULT  # the robot faulted
EXIT_INTERRUPTED = ExitCode.SIGINT  # a second Ctrl-C while stopping
EXIT_BROKEN_PIPE = ExitCode.BROKEN_PIPE  # 128 + SIGPIPE: a writer whose reader went away

#: The sub-commands in the order ``--help`` lists them: (name, module, one-line help). Only the
#: module of the command being run is imported (``validate`` must not pay for the CAN stack,
#: plotting or the console); the others appear in ``--help`` by this line, which
#: ``tests/test_cli_imports.py`` checks against each module's own ``add_parser(help=...)``.
COMMANDS: tuple[tuple[str, str, str], ...] = (
    ("validate", "validate", "check mission files (and pipe files): every error with file, line and column"),
    ("schema", "schema", "print the JSON Schema of mission files (draft 2020-12)"),
    ("dry-run", "dry_run", "run a mission on the simulator and write a run directory"),
    ("run", "run", "run a mission on its backend (or --backend NAME)"),
    ("graph", "graph", "print the mission's compiled state machine (Mermaid stateDiagram-v2)"),
    ("plot", "plot", "plot a run directory like the paper's Fig. 13 (PNG)"),
    ("transient", "transient", "contact-loss response at a T-branch (n3(t), Δθ3, Δψ2)"),
    ("campaign", "campaign", "Monte Carlo dry-runs: T-branch success rates with 95%% intervals"),
    ("tune", "tune", "search the T-branch settings (Optuna over campaigns) and write the tuned mission"),
    ("emulate", "emulate", "run the robot emulator on a CAN bus (real time)"),
    ("replay", "replay", "replay a CAN run's frame log through the engine offline"),
    ("export-log", "export_log", "write a CAN run's frame log as candump text"),
    ("summarize", "summarize", "rebuild summary.json of a run directory from its telemetry and events"),
    ("report", "report", "the inspection report of a run or campaign directory (HTML, Markdown or PDF)"),
    ("calibrate", "calibrate", "estimate robot parameters from recorded runs and write a robot file"),
    ("compare", "compare", "a recorded run beside the simulator's prediction of it (residuals and a plot)"),
    ("view", "view", "serve the web console over a finished run (read-only, scrub the timeline)"),
)
#: The command modules, in ``--help`` order.
COMMAND_MODULES = tuple(module for _name, module, _help in COMMANDS)
#: ``build_parser`` with every command module registered.
ALL_COMMANDS = "*"


class _Parser(argparse.ArgumentParser):
    """argparse that exits 2 with a one-line message (its default) but never a traceback."""

    #: The sub-command parsers by name (top-level parser only), so an argument a
    #: sub-command does not know is reported with that sub-command's usage.
    commands: dict[str, argparse.ArgumentParser]


class _VersionAction(argparse.Action):
    """argparse's ``version`` action, reading the version only when asked (importlib.metadata is not light)."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        from airo_mission import __version__

        sys.stdout.write(f"{parser.prog} {__version__}\n")
        parser.exit()


def command_name(argv: Sequence[str]) -> str | None:
    """The sub-command ``argv`` names: its first word that is not an option (None: ``--help`` alone)."""
    for word in argv:
        if word == "--":
            return None
        if not word.startswith("-"):
            return word
    return None


def build_parser(command: str | None = ALL_COMMANDS) -> _Parser:
    """The parser with ``command``'s module registered (:data:`ALL_COMMANDS`: every module; None: none).

    Every other command is a placeholder with its help line, so ``--help``
    lists them all and a mistyped name gets argparse's "invalid choice"
    with every choice, without importing one command module.
    """
    parser = _Parser(
        prog="airo-mission",
        description="Write, check, simulate and run AIRo-5.2 in-pipe robot missions.",
    )
    parser.add_argument("--version", action=_VersionAction, nargs=0, help="show the version and exit")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for name, module, help_text in COMMANDS:
        if command in (ALL_COMMANDS, name):
            importlib.import_module(f"airo_mission.commands.{module}").register(sub)
        else:
            sub.add_parser(name, help=help_text, add_help=False)
    parser.commands = dict(sub.choices)
    return parser


def describe_os_error(exc: OSError) -> str:
    """``PATH: cause`` (or ``SRC -> DST: cause``) of an OS error, as the one line the user sees."""
    cause = exc.strerror or str(exc) or type(exc).__name__
    if exc.filename is not None and exc.filename2 is not None:
        return f"{exc.filename} -> {exc.filename2}: {cause}"
    if exc.filename is not None:
        return f"{os.fsdecode(exc.filename)}: {cause}"
    return cause


#: Options that name what a command writes, for an OS error that names no file (``write()`` on a full disk).
_OUTPUT_OPTIONS = ("out", "output", "plot", "run_dir", "resume")
_STDOUT = "standard output"


class _GuardedStdout:
    """stdout for the length of a command: a failed write names ``standard output``; a closed pipe is noted.

    A ``write()`` that fails (``> /dev/full``) raises an OSError without a
    file name, like any other failed write, so the boundary could not tell
    it from a full run directory. A reader that went away (``| head -c1``)
    is not an error of the command: the rest of its output is dropped, the
    command finishes (its files are written) and keeps its exit code, or 141
    instead of 0. Everything else passes through unchanged.
    """

    def __init__(self, stream: object) -> None:
        self.stream = stream
        self.broken = False

    def _guard(self, name: str, *a: object) -> object:
        if self.broken:
            return None
        try:
            return getattr(self.stream, name)(*a)
        except BrokenPipeError:
            self.broken = True
            _silence_stdout()
            return None
        except OSError as exc:
            raise OSError(exc.errno, exc.strerror, _STDOUT) from None

    def write(self, text: str) -> int:
        self._guard("write", text)
        return len(text)

    def flush(self) -> None:
        self._guard("flush")

    def __getattr__(self, name: str) -> object:
        return getattr(self.stream, name)


def _os_error_line(exc: OSError, args: argparse.Namespace) -> str:
    """The one line for an OS error: its own path (or standard output), else the command's output."""
    if exc.filename == _STDOUT:
        return f"cannot write standard output: {exc.strerror or exc}"
    if exc.filename is not None:
        return describe_os_error(exc)
    cause = exc.strerror or str(exc) or type(exc).__name__
    for name in _OUTPUT_OPTIONS:
        target = getattr(args, name, None)
        if target:
            return f"cannot write {target}: {cause}"
    return cause


def _error(message: str) -> None:
    """One line on stderr, whatever the message holds (names are escaped, newlines too)."""
    try:
        print(f"airo-mission: error: {printable(message)}", file=sys.stderr)
    except OSError:
        pass  # stderr is gone too: the exit code is all that is left


def _silence_stdout() -> None:
    """After a broken pipe: point stdout at /dev/null so the interpreter's final flush cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; every error the user can cause is one line on stderr and an exit code.

    The boundary: the project's errors and every OSError (disk full, read-only,
    permission denied, name too long: ``PATH: cause``) exit 2; a broken pipe on
    stdout lets the command finish and keeps its exit code, 141 instead of 0
    (its output was lost); stdout is flushed here, so output that cannot be
    written (``> /dev/full``) is one line and a non-zero exit too.
    """
    try:
        args = _start(sys.argv[1:] if argv is None else list(argv))
    except KeyboardInterrupt:
        # Ctrl-C while the command's modules load (up to a second): a stop, not a traceback
        _error("interrupted while starting")
        return EXIT_INTERRUPTED
    if args is None:
        return EXIT_INVALID
    guarded = _GuardedStdout(sys.stdout)
    sys.stdout = guarded  # type: ignore[assignment]
    try:
        code = _run_command(args)
        try:
            guarded.flush()  # inside the boundary: output that cannot be written is an error too
        except OSError as exc:
            _silence_stdout()
            _error(_os_error_line(exc, args))
            return code if code != EXIT_OK else EXIT_INVALID
        if guarded.broken and code == EXIT_OK:
            return EXIT_BROKEN_PIPE  # the output was lost: not a success
        return code
    finally:
        if sys.stdout is guarded:
            sys.stdout = guarded.stream  # type: ignore[assignment]


def _start(argv: list[str]) -> argparse.Namespace | None:
    """Start-up inside the boundary: the named command's module imported, its arguments parsed.

    None when there is no command to run (its help went to stderr). argparse's
    own errors exit 2 through SystemExit, as always.
    """
    parser = build_parser(command_name(argv))
    args, unknown = parser.parse_known_args(argv)
    if unknown:
        # "airo-mission dry-run: error: unrecognized arguments: -o", with dry-run's usage
        where = parser.commands.get(getattr(args, "command", None) or "", parser)
        where.error(f"unrecognized arguments: {' '.join(unknown)}")
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return None
    return args


def _run_command(args: argparse.Namespace) -> int:
    """The command inside the error boundary (see :func:`main`)."""
    try:
        code = int(args.func(args))
    except MissionFileError as exc:
        for item in exc.errors or ():
            _error(item.format())
        if not exc.errors:
            _error(str(exc))
        return EXIT_INVALID
    except AiroMissionError as exc:
        _error(str(exc))
        return EXIT_INVALID
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as exc:
        if exc.errno == errno.EPIPE:  # pragma: no cover - BrokenPipeError above
            return EXIT_BROKEN_PIPE
        _error(_os_error_line(exc, args))
        return EXIT_INVALID
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED  # a second Ctrl-C while the command was already stopping
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
