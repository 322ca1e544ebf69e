"""The report as a reader gets it: HTML rendered by headless Chromium, PDF pages with the text in them."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest
from report_helpers import INSPECTION_ROUTE, OPERATOR, dry_run

from airo_mission.cli import main

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
#: The report's title rule (#2b5d8a in base.html.j2): Chromium's own error pages never draw it.
TITLE_RULE_RGB = (43, 93, 138)


@pytest.fixture(scope="module")
def route_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return dry_run(tmp_path_factory.mktemp("route") / "run", INSPECTION_ROUTE, "--operator", OPERATOR)


@pytest.mark.skipif(CHROMIUM is None, reason="chromium is not installed (apt-get install -y chromium)")
def test_html_renders_in_headless_chromium(route_run: Path, tmp_path: Path) -> None:
    from PIL import Image

    html = tmp_path / "report.html"
    assert main(["report", str(route_run), "-o", str(html)]) == 0
    shot = tmp_path / "shot.png"
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
             "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={profile}",
             "--window-size=1200,2400", f"--screenshot={shot}", html.resolve().as_uri()],
            check=True, capture_output=True, timeout=120,
        )
    pixels = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
    assert pixels.shape[0] >= 2000 and pixels.shape[1] >= 1000
    grey = pixels.mean(axis=2)
    assert grey.std() > 20.0  # not a blank page
    assert (grey < 200).mean() > 0.02  # text, tables and images cover a real share of it
    rule = np.all(np.abs(pixels - np.array(TITLE_RULE_RGB)) < 12, axis=2)
    assert rule[:200].sum() > 300  # our page, not an error page: the title rule is drawn near the top


def test_pdf_has_pages_with_the_report_in_them(route_run: Path, tmp_path: Path) -> None:
    try:
        import weasyprint  # noqa: F401
    except ImportError:
        pytest.skip("the report extra is not installed: pip install -e '.[report]'")
    except OSError as exc:  # installed, but the system's pango is missing
        pytest.skip(f"WeasyPrint cannot load its system libraries ({exc}); .ci/run apt-installs them")
    from pypdf import PdfReader

    pdf = tmp_path / "report.pdf"
    assert main(["report", str(route_run), "--format", "pdf", "-o", str(pdf)]) == 0
    reader = PdfReader(pdf)
    assert len(reader.pages) >= 2
    text = " ".join(" ".join(page.extract_text().split()) for page in reader.pages)
    for needle in ("Inspection report: inspection-route", "weld 1", "branch line", OPERATOR, "tee, exit branch"):
        assert needle in text, needle
