"""``plot``: the distance axis, every state labelled, failed attempts marked, and -o that writes what it says."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from report_helpers import COURSE_D, COURSE_D_FAILING_SEED, dry_run

from airo_mission.cli import main
from airo_mission.telemetry.causes import AT_JUNCTION
from airo_mission.telemetry.plot import plot_figure, read_telemetry

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def failing_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return dry_run(tmp_path_factory.mktemp("d") / "run", COURSE_D, "--seed", str(COURSE_D_FAILING_SEED))


def _texts(ax: object) -> list[str]:
    return [t.get_text() for t in ax.texts]  # type: ignore[attr-defined]


@pytest.mark.parametrize("x_axis, xlabel", [("time", "time [s]"), ("distance", "distance along the pipe")])
def test_every_state_is_labelled_and_failed_attempts_are_marked(failing_run: Path, x_axis: str, xlabel: str) -> None:
    import matplotlib.pyplot as plt

    fig = plot_figure(failing_run, x_axis)
    try:
        axes = fig.axes
        assert axes[3].get_xlabel().startswith(xlabel)
        states = read_telemetry(failing_run)["state"]
        runs = sum(1 for i, s in enumerate(states) if i == 0 or states[i - 1] != s)
        labels = _texts(axes[3])
        assert len(labels) == runs  # one label per state visit, the 0.5 s traverses of failed attempts too
        assert labels.count("1 traverse") == 3 and labels.count("1 backoff") == 2
        marks = _texts(axes[0])
        assert marks == [f"✗ attempt 1: {AT_JUNCTION}", f"✗ attempt 2: {AT_JUNCTION}"]
    finally:
        plt.close(fig)


def test_plot_x_distance_writes_the_png(failing_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "chainage.png"
    assert main(["plot", str(failing_run), "--x", "distance", "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == PNG
    assert sorted(p.name for p in tmp_path.iterdir()) == ["chainage.png"]  # no temp file left beside it


@pytest.mark.parametrize("target, message", [("{tmp}", "is a directory"), ("{tmp}/plot", "must end in .png"),
                                             ("{tmp}/plot.jpg", "must end in .png"),
                                             ("{tmp}/no/plot.png", "does not exist")])
def test_plot_o_refuses_what_it_cannot_write_exactly(
    failing_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], target: str, message: str
) -> None:
    before = sorted(tmp_path.rglob("*"))
    assert main(["plot", str(failing_run), "-o", target.format(tmp=tmp_path)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1
    assert sorted(tmp_path.rglob("*")) == before  # nothing written anywhere


@pytest.mark.skipif(not os.path.exists("/dev/full"), reason="no /dev/full on this system")
def test_plot_to_a_full_device_is_one_line(failing_run: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plot", str(failing_run), "-o", "/dev/full"]) == 2
    err = capsys.readouterr().err
    assert "/dev/full" in err and "No space left" in err and len(err.strip().splitlines()) == 1


def test_an_existing_png_is_replaced_whole(failing_run: Path, tmp_path: Path) -> None:
    out = tmp_path / "p.png"
    out.write_bytes(b"old")
    assert main(["plot", str(failing_run), "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == PNG and (out.stat().st_mode & 0o777) == 0o666 & ~_umask()


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
