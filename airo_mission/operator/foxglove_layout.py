"""The Foxglove layout shipped as docs/foxglove-layout.json, built with foxglove-sdk's layout types.

Plots of ψ1, ψ2, θ3 against θ3d, τ3 against τ3d, the state (and command
mode) as state transitions, and the event log as raw messages; all on the
channels of run.mcap and of ``--foxglove``, so one layout serves both.
Regenerate after changing a channel: ``python -m airo_mission.operator.foxglove_layout``
(a test checks the committed file equals :func:`layout_json`).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import foxglove.layouts as fl

__all__ = ["layout", "layout_json"]


def layout() -> Any:
    def plot(title: str, *series: tuple[str, str]) -> fl.PlotPanel:
        return fl.PlotPanel(title=title, config=fl.PlotConfig(
            paths=[fl.PlotSeries(value=f"/telemetry.{field}", label=label) for field, label in series],
            show_legend=True, x_axis_val="timestamp"))

    plots = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(proportion=1, content=plot("ψ1 [deg]", ("psi1_deg", "ψ1"))),
        fl.SplitItem(proportion=1, content=plot("ψ2 [deg]", ("psi2_deg", "ψ2"))),
        fl.SplitItem(proportion=1, content=plot("θ3 / θ3d [deg]", ("theta3_deg", "θ3"), ("theta3d_deg", "θ3d"))),
        fl.SplitItem(proportion=1, content=plot("τ3 / τ3d [Nm]", ("tau3_nm", "τ3"), ("tau3d_nm", "τ3d"))),
    ])
    side = fl.SplitContainer(direction="column", items=[
        fl.SplitItem(proportion=1, content=fl.StateTransitionsPanel(title="state", config=fl.StateTransitionsConfig(
            paths=[fl.StateTransitionsSeries(value="/state.state", label="state"),
                   fl.StateTransitionsSeries(value="/telemetry.mode", label="mode")]))),
        fl.SplitItem(proportion=2, content=fl.RawMessagesPanel(title="events", config=fl.RawMessagesConfig(
            topic_path="/events", default_expanded=True))),
    ])
    return fl.Layout(content=fl.SplitContainer(direction="row", items=[
        fl.SplitItem(proportion=2, content=plots), fl.SplitItem(proportion=1, content=side)]))


def layout_json() -> str:
    """The layout file's text."""
    return json.dumps(json.loads(layout().to_json()), indent=2, ensure_ascii=False) + "\n"


def main() -> None:
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs") / "foxglove-layout.json"
    out.write_text(layout_json(), encoding="utf-8")
    print(f"wrote {out}", file=sys.stderr)


if __name__ == "__main__":
    main()
