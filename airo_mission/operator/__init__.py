"""Channels an operator watches and steers a run through: the terminal live view, status lines,
the web console (``console/``) and the Foxglove bridge.

They read the run's rows and events (never simulator ground truth: what the
engine decided from sensor frames) and put commands on the session's queue;
they decide nothing the engine decides. docs/operating.md is the operator's page.
"""

__all__: list[str] = []
