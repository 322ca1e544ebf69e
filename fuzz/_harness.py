"""Shared driver of the fuzz targets: atheris when installed, else a plain corpus replay.

``python fuzz/fuzz_X.py [atheris/libFuzzer options] [CORPUS_DIR...]`` fuzzes
with atheris (``pip install airo-mission[fuzz]``). Without atheris the same
command replays the files given (or the target's regression directory
``tests/data/fuzz/<name>/``) through the target once each, so a crash kept
as a regression file reproduces anywhere. ``replay(target, paths)`` is what
the test suite calls.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Callable, Iterable
from contextlib import AbstractContextManager
from pathlib import Path

__all__ = ["REGRESSIONS", "corpus_files", "replay", "main", "instrumented"]

REGRESSIONS = Path(__file__).resolve().parent.parent / "tests" / "data" / "fuzz"


def instrumented(module_name: str) -> AbstractContextManager[object]:
    """atheris' import instrumentation when a target runs as a script with atheris; else nothing."""
    if module_name == "__main__":
        try:
            import atheris
        except ImportError:
            pass
        else:
            return atheris.instrument_imports()  # type: ignore[no-any-return]
    return contextlib.nullcontext()


def corpus_files(name: str) -> list[Path]:
    """Every regression and seed file of one target, sorted."""
    root = REGRESSIONS / name
    return sorted(p for p in root.rglob("*") if p.is_file()) if root.is_dir() else []


def replay(target: Callable[[bytes], None], paths: Iterable[Path]) -> int:
    """Run ``target`` on each file's bytes; an unexpected exception propagates. Returns the count."""
    n = 0
    for path in paths:
        target(Path(path).read_bytes())
        n += 1
    return n


def main(name: str, target: Callable[[bytes], None]) -> None:
    try:
        import atheris
    except ImportError:
        args = [a for a in sys.argv[1:] if not a.startswith("-")]
        paths: list[Path] = []
        for a in args or [str(REGRESSIONS / name)]:
            p = Path(a)
            paths.extend(sorted(x for x in p.rglob("*") if x.is_file()) if p.is_dir() else [p])
        n = replay(target, paths)
        print(f"atheris not installed: replayed {n} file(s) through {name} without a crash", file=sys.stderr)
        return
    atheris.Setup(sys.argv, target)
    atheris.Fuzz()
