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
from airo_mission.telemetry.run_lock import RunDirClaim, claim_existing, claim_run_dir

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
    run_dir_claim: RunDirClaim | None = None,
) -> RunResult:
    """Run a loaded mission to the end and return its result (see module docstring).

    ``backend`` passes a ready instance (replay, CAN tests); otherwise the
    backend named ``backend_name`` (default: the mission's) is built through
    the registry. ``record=False`` keeps everything in memory. ``resume``
    names a run directory to continue from its checkpoint (``out_dir`` is then
    not used; the seed defaults to the checkpoint's); a ResumeError (exit 2)
    when it cannot be resumed with this mission file and backend.

    The run directory is claimed and locked for the run
    (:mod:`airo_mission.telemetry.run_lock`) and released when it ends;
    ``run_dir_claim`` passes a directory the caller has claimed already (a
    backend that writes into it, e.g. the CAN frame log) — execute then uses
    its path for ``out_dir``/``resume`` and leaves the release to the caller.
    """
    plan = make_plan(loaded, detector_override=detector_override)
    claim = run_dir_claim
    if claim is None and (resume is not None or record):
        claim = claim_existing(Path(resume)) if resume is not None else claim_run_dir(
            out_dir, loaded.mission.name, runs_root
        )
    try:
        return _execute_claimed(
            loaded, plan, claim.path if claim is not None else None, backend_name=backend_name, backend=backend,
            seed=seed, detector_override=detector_override, clock=clock, stop=stop, resume=resume is not None,
        )
    finally:
        if claim is not None and claim is not run_dir_claim:
            claim.release()


def _execute_claimed(
    loaded: LoadedMission,
    plan: Any,
    claimed: Path | None,
    *,
    backend_name: str | None,
    backend: Backend | None,
    seed: int | None,
    detector_override: dict[str, dict[str, Any]] | None,
    clock: Clock | None,
    stop: StopRequest | None,
    resume: bool,
) -> RunResult:
    """:func:`execute` once the run directory (``claimed``, None when not recording) is held."""
    point: ResumePoint | None = None
    if resume:
        assert claimed is not None
        point = prepare_resume(claimed, loaded)
        run_dir: Path | None = point.run_dir
        if seed is None:
            seed = point.checkpoint.seed
    else:
        run_dir = claimed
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
