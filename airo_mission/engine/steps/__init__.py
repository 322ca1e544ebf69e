"""Built-in step kinds: straight, bend, tbranch, inspect, return (registered by entry points)."""

from airo_mission.engine.steps.base import ProgressWatch, StepBehaviour, StepSpec

__all__ = ["StepBehaviour", "StepSpec", "ProgressWatch"]
