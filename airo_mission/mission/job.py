"""The job data of a mission file: who the run is for and where (the inspection report's header)."""

from __future__ import annotations

from pydantic import Field

from airo_mission.mission.pipe import StrictModel

__all__ = ["JobInfo"]


class JobInfo(StrictModel):
    """Who the run is for and where: the header of the inspection report (``airo-mission report``).

    Every field is optional free text; ``--operator NAME`` on run/dry-run
    names the operator when the mission file does not.
    """

    site: str = Field("", max_length=200, description="site or street of the inspection")
    pipe_id: str = Field("", max_length=200, description="the client's identifier of the pipe run")
    client: str = Field("", max_length=200)
    operator: str = Field("", max_length=200, description="who drove the robot")
    notes: str = Field("", max_length=10_000)
