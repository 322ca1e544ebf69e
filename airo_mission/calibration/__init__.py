"""Calibration: robot parameters from recorded runs, robot settings for the simulator, a run beside its prediction."""
