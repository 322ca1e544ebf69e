"""Built-in step kinds: straight, bend, tbranch, inspect, return (registered by entry points)."""

from airo_mission.engine.steps.base import ProgressWatch, Step, StepSpec

__all__ = ["Step", "StepSpec", "ProgressWatch"]
