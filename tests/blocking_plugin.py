"""A detector plugin that blocks inside ``update`` and swallows every exception while it blocks.

The worst a plugin can do to the tick loop short of crashing the process: the
stop watchdog (engine/watchdog.py) must brake and end the run anyway. Run as a
script it is the child of tests/test_engine_watchdog.py: the command line's
signal handlers around one dry-run of course A with this detector, every
command sent logged with its ``time.monotonic()`` (the clock the parent
shares) to ``commands.log``, ``blocked`` written when it starts blocking.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

from airo_mission.backends.base import Backend, Command
from airo_mission.detection.base import Detection, Detector, DetectorSample

ROOT = Path(__file__).resolve().parent.parent


class BlockingDetector(Detector):
    """Blocks at its ``block_at``-th sample for ``block_s`` (forever by default), deaf to signals' exceptions."""

    name = "blocking"
    block_at = 3
    block_s = float("inf")
    marker: Path | None = None

    def reset(self) -> None:
        self.n = 0

    def update(self, sample: DetectorSample) -> Detection | None:
        self.n += 1
        if self.n == self.block_at:
            if self.marker is not None:
                self.marker.write_text("blocked", encoding="utf-8")
            until = time.monotonic() + self.block_s
            while time.monotonic() < until:
                try:
                    time.sleep(min(0.05, max(0.0, until - time.monotonic())))
                except BaseException:  # noqa: BLE001 - the point: a plugin that ignores KeyboardInterrupt too
                    pass
        return None


class LoggedBackend:
    """Every command sent, with its monotonic time, to a file written at once (the process may be ended)."""

    def __init__(self, inner: Backend, log: Path) -> None:
        self._inner = inner
        self._log = log.open("a", encoding="utf-8", buffering=1)

    def send(self, command: Command) -> None:
        self._inner.send(command)
        self._log.write(f"{time.monotonic():.6f} {command.mode.name}\n")

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


def main(out: Path) -> int:
    from airo_mission.backends.sim.backend import SimBackend
    from airo_mission.engine.session import Session
    from airo_mission.engine.signals import StopRequest, stop_on_signals
    from airo_mission.mission.loader import load_mission
    from airo_mission.registry import DETECTORS, Registry

    loaded = load_mission(ROOT / "missions" / "course-A.yaml")
    BlockingDetector.marker = out.parent / "blocked"
    detectors = Registry(DETECTORS, "detector")
    detectors.register("blocking", BlockingDetector)
    sim = SimBackend(loaded.pipe, loaded.robot, loaded.mission.backend.options)
    backend = LoggedBackend(sim, out.parent / "commands.log")
    stop = StopRequest()
    session = Session(loaded, backend=backend, out_dir=out, stop=stop, detectors=detectors,  # type: ignore[arg-type]
                      detector_override={"blocking": {}})
    with stop_on_signals(stop):
        result = session.run()
    return result.exit_code


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1])))
