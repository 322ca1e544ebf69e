"""T-branch detectors behind one interface; the paper's eq. (18) detector is ``moving_average``."""

from airo_mission.detection.base import Detection, Detector, DetectorSample

__all__ = ["Detector", "DetectorSample", "Detection"]
