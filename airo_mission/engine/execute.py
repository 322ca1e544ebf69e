"""``execute``: build the plan, the run directory and the backend, then run a loaded mission to the end.

The one-call entry point the command line, campaigns and tests use. For a
resume (``resume=RUN_DIR``) it checks the checkpoint against the mission file
and backend, sets the backend's old files aside, re-drives a simulated backend
to the checkpoint (:mod:`airo_mission.engine.catch_up`) and hands the runner
the resume point. ``Runner`` is imported inside the function:
:mod:`airo_mission.engine.runner` re-exports this module's names.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from airo_mission.backends.base import Backend, BackendContext
from airo_mission.engine.checkpoint import ResumeError
from airo_mission.engine.clock import Clock
from airo_mission.engine.plan import make_plan
from airo_mission.engine.resume import ResumePoint, prepare_resume, set_aside_backend_files
from airo_mission.engine.signals import StopRequest
from airo_mission.mission.loader import LoadedMission
from airo_mission.registry import BACKENDS, Registry
from airo_mission.telemetry.recorder import Recorder
from airo_mission.telemetry.run_dir import make_run_dir

if TYPE_CHECKING:
    from airo_mission.engine.runner import RunResult

__all__ = ["execute", "backend_options"]


def backend_options(loaded: LoadedMission, name: str) -> Any:
    """The mission's options when it names this backend, else that backend's defaults."""
    spec = loaded.mission.backend
    if spec.name == name:
        return spec.options
    from airo_mission.mission import model as m  # the option models live with the mission

    defaults = {"sim": m.SimOptions, "can": m.CanOptions}
    return defaults[name]() if name in defaults else {}


def execute(
    loaded: LoadedMission,
    *,
    backend_name: str | None = None,
    backend: Backend | None = None,
    out_dir: Path | None = None,
    seed: int | None = None,
    detector_override: dict[str, dict[str, Any]] | None = None,
    record: bool = True,
    clock: Clock | None = None,
    stop: StopRequest | None = None,
    runs_root: Path = Path("runs"),
    resume: Path | None = None,
) -> RunResult:
    """Run a loaded mission to the end and return its result (see module docstring).

    ``backend`` passes a ready instance (replay, CAN tests); otherwise the
    backend named ``backend_name`` (default: the mission's) is built through
    the registry. ``record=False`` keeps everything in memory. ``resume``
    names a run directory to continue from its checkpoint (``out_dir`` is then
    not used; the seed defaults to the checkpoint's); a ResumeError (exit 2)
    when it cannot be resumed with this mission file and backend.
    """
    plan = make_plan(loaded, detector_override=detector_override)
    point: ResumePoint | None = None
    if resume is not None:
        point = prepare_resume(Path(resume), loaded)
        run_dir: Path | None = point.run_dir
        if seed is None:
            seed = point.checkpoint.seed
    else:
        run_dir = make_run_dir(out_dir, loaded.mission.name, runs_root) if record else None
    summary_seed = seed
    if backend is None:
        name = backend_name or loaded.mission.backend.name
        cls = Registry(BACKENDS, "backend").get(name)
        options = backend_options(loaded, name)
        backend = cls.from_context(
            BackendContext(loaded.mission, loaded.pipe, loaded.robot, options, run_dir=run_dir, seed=seed)
        )
        if summary_seed is None:
            summary_seed = getattr(options, "seed", None)
    if point is not None:
        if type(backend).__name__ != point.checkpoint.backend:
            raise ResumeError(
                f"--resume {point.run_dir}: the run was made with the {point.checkpoint.backend} backend, "
                f"not {type(backend).__name__}; resume it with the same backend"
            )
        set_aside_backend_files(point)  # before the backend opens and writes its own files
        caught_up, silent = False, None
        if backend.simulated_time:
            from airo_mission.engine.catch_up import catch_up  # imports the runner

            silent = catch_up(loaded, backend, point, detector_override=detector_override, seed=summary_seed)
            caught_up = True
    from airo_mission.engine.runner import Runner

    runner = Runner(
        plan,
        backend,
        clock=clock,
        recorder=Recorder(run_dir, append=point is not None),
        seed=summary_seed,
        stop=stop,
        resume=point,
    )
    if point is not None:
        runner.caught_up = caught_up
        if silent is not None:
            runner.tau_filter = silent.tau_filter
    return runner.run()
