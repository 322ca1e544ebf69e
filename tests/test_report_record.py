"""The inspection record (issue 26 item 4): codes and notes, named features, the pipe, and what the run was.

grep-style checks on the files a crew gets: the code and note of an inspect
step in observations.csv and report.html; "simulat" in a dry-run's report
(on every PDF page), not in the report of a run on the CAN backend; a tee
named in the pipe file named in the report, with the pipe's size, material
and chainage datum.
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import pytest
from can_helpers import run_sil, straight_mission, write_mission

from airo_mission.cli import main
from airo_mission.mission.loader import load_pipe
from airo_mission.report.builder import SIM_MARKS, build_report

PIPE = """\
version: 1
name: named-main
inner_diameter_m: 0.104
material: cast iron
nominal_size: 4 in
chainage_datum: {reference: valve V12, offset_m: 3.5}
segments:
  - straight: {length_m: 1.0}
  - tee: {id: T1, name: "service tee, No. 12", entry: main, exit: main}
  - straight: {length_m: 1.0}
  - tee: {id: T2, entry: main, exit: branch}
  - straight: {length_m: 1.0}
"""
MISSION = """\
version: 1
name: named-route
pipe: pipe.yaml
backend:
  sim: {seed: 3}
control: {torque_nm: -1.0, speed_mps: 0.05}
job: {site: "12 Main St", client: "ACME gas"}
steps:
  - straight: {distance_m: 0.5}
  - inspect: {label: "joint", dwell_s: 1.0, code: "JN", note: "joint with a visible gap"}
  - straight: {distance_m: 0.4}
  - tbranch: {exit: main}
  - straight: {distance_m: 0.8}
  - tbranch: {exit: branch}
  - straight: {distance_m: 0.2}
"""


@pytest.fixture(scope="module")
def dry_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("record")
    (root / "pipe.yaml").write_text(PIPE, encoding="utf-8")
    (root / "mission.yaml").write_text(MISSION, encoding="utf-8")
    (root / "ops.yaml").write_text('- {at_s: 5.0, command: note, args: {text: "gas smell at the joint"}}\n',
                                   encoding="utf-8")
    assert main(["dry-run", str(root / "mission.yaml"), "--out", str(root / "run"),
                 "--operator-script", str(root / "ops.yaml")]) == 0
    return root / "run"


def test_code_and_note_of_an_inspect_step_in_observations_and_report(dry_run: Path) -> None:
    csv = (dry_run / "observations.csv").read_text(encoding="utf-8")
    assert ",JN,joint with a visible gap" in csv
    html = build_report(dry_run, "html").decode()
    assert "<td>JN</td><td>joint with a visible gap</td>" in html
    assert "| JN | joint with a visible gap |" in build_report(dry_run, "md").decode()


def test_a_live_note_at_its_chainage_in_observations_and_report(dry_run: Path) -> None:
    rows = list(csv.DictReader(io.StringIO((dry_run / "observations.csv").read_text(encoding="utf-8"))))
    (note,) = [r for r in rows if r["note"] == "gas smell at the joint"]
    assert note["kind"] == "operator" and 0.2 < float(note["distance_m"]) < 0.3  # 5 s at 0.05 m/s
    html = build_report(dry_run, "html").decode()
    assert f'<td class="num">{float(note["distance_m"]):.2f}</td>' in html and "<td>gas smell at the joint</td>" in html


def test_a_named_tee_the_pipe_and_its_datum_in_the_report(dry_run: Path) -> None:
    html = build_report(dry_run, "html").decode()
    assert "tee, exit main taken (T1 service tee, No. 12)" in html and "tee, exit branch taken (T2)" in html
    assert "4 in nominal, 104 mm inner diameter, cast iron" in html
    assert "the launch point, 3.50 m from valve V12" in html and "<th>from datum [m]</th>" in html
    assert "<td>joint with a visible gap</td><td class=\"num\"></td><td class=\"num\">4.00</td>" in html  # 0.50 + 3.50
    # the run's copy of the pipe file keeps the names and loads back equal, without empty ids
    copy = (dry_run / "pipe.yaml").read_text(encoding="utf-8")
    assert "id: null" not in copy and "name: service tee, No. 12" in copy
    assert load_pipe(str(dry_run / "pipe.yaml")) == load_pipe(str(dry_run.parent / "pipe.yaml"))


def test_a_dry_run_report_is_marked_simulated_on_every_page(dry_run: Path) -> None:
    html = build_report(dry_run, "html").decode()
    assert html.count(SIM_MARKS["sim"]) >= 3  # the bar, the @page box of every printed page, the foot
    assert "simulat" in build_report(dry_run, "md").decode().lower()
    weasyprint = pytest.importorskip("weasyprint")
    try:
        pages = weasyprint.HTML(string=html).render().pages
    except OSError as exc:  # WeasyPrint without pango
        pytest.skip(f"WeasyPrint cannot load its libraries: {exc}")
    assert len(pages) >= 2
    for page in pages:
        assert "SIMULATED" in " ".join(_texts(page._page_box)), f"page {pages.index(page) + 1} has no mark"


def _texts(box: object) -> list[str]:
    out = [box.text] if isinstance(getattr(box, "text", None), str) else []
    for child in getattr(box, "children", None) or []:
        out += _texts(child)
    return out


def test_no_mark_on_a_run_on_the_can_backend(tmp_path: Path) -> None:
    loaded = write_mission(tmp_path, straight_mission(0.05))
    result, _ = run_sil(loaded, tmp_path / "run")
    assert result.summary["backend"] == "can" and result.summary["result"] == "completed"
    html = build_report(tmp_path / "run", "html").decode()
    assert "simulat" not in html.lower() and "emulat" not in html.lower() and 'class="sim-mark"' not in html
    # its frames played back are not a live run: the replay's record says so, and its report
    assert main(["replay", str(tmp_path / "run"), "--mission", str(loaded.path), "--out", str(tmp_path / "re")]) == 0
    assert SIM_MARKS["replay"] in build_report(tmp_path / "re", "html").decode()


def test_an_emulated_run_is_marked(tmp_path: Path) -> None:
    mission = tmp_path / "m.yaml"
    mission.write_text(straight_mission(0.05), encoding="utf-8")
    assert main(["run", str(mission), "--backend", "can", "--emulate", "--out", str(tmp_path / "run")]) == 0
    assert SIM_MARKS["can-emulated"] in build_report(tmp_path / "run", "html").decode()


@pytest.mark.parametrize("segment, message", [
    ("- tee: {id: T1, entry: main, exit: branch}", "both have id 'T1'"),
    ("- tee: {name: \"a\\nb\", entry: main, exit: branch}", "name"),
    ("- tee: {label: T9, entry: main, exit: branch}", "label"),
])
def test_pipe_file_feature_errors_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                               segment: str, message: str) -> None:
    text = PIPE.replace("- tee: {id: T2, entry: main, exit: branch}", segment)
    (tmp_path / "p.yaml").write_text(text, encoding="utf-8")
    assert main(["validate", str(tmp_path / "p.yaml")]) == 2
    out = capsys.readouterr()
    said = (out.out + out.err).strip()  # validate reports a file's errors on stdout, file:line:col first
    assert message in said and "Traceback" not in said and len(said.splitlines()) == 1, said
