"""The mission engine: a validated mission compiled into a state machine that drives a backend.

Entry points: :func:`airo_mission.engine.runner.execute` (run a loaded mission
to the end), :class:`airo_mission.engine.runner.Runner` (``tick()`` /
``run()``), :func:`airo_mission.engine.plan.make_plan` (configuration only),
:func:`airo_mission.engine.machine.mermaid` (the diagram). See docs/engine.md.
Submodules are imported on demand so ``import airo_mission.engine`` stays light.
"""

__all__: list[str] = []
