"""The simulator backend: AIRo-5.2 firmware model + plant + noise, in simulated time.

``SimBackend`` lives in :mod:`airo_mission.backends.sim.backend` (the ``sim``
entry point); the physics is split into one module per idea (see
docs/simulator.md). Nothing is imported here, so the registry stays lazy.
"""
