"""The CLI's OS-error boundary, driven by real file systems: a full tmpfs, a read-only bind mount,
/dev/full as stdout, a closed pipe, a name too long (issue 19).

Mounting needs root (CAP_SYS_ADMIN); without it those tests are skipped with the reason.
Every case is a real subprocess of the installed command: one line on stderr, no traceback,
the exit code of the contract, nothing half-written left behind.
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from airo_mission.cli import describe_os_error

ROOT = Path(__file__).resolve().parent.parent
SURVEY = ROOT / "missions" / "survey.yaml"
COURSE_B = ROOT / "missions" / "course-B.yaml"


def _cli(*args: str, cwd: Path, stdout: int | None = subprocess.PIPE) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "airo_mission.cli", *args],
        cwd=cwd, stdout=stdout, stderr=subprocess.PIPE, text=True, timeout=300,
    )


def _one_error_line(err: str, *needles: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("airo-mission: error: ") and "Traceback" not in err, err
    for needle in needles:
        assert needle in lines[0], err
    return lines[0]


def _mount(*args: str) -> None:
    done = subprocess.run(["mount", *args], capture_output=True, text=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount here ({' '.join(args)}): {done.stderr.strip() or done.returncode}")


def _umount(path: Path) -> None:
    subprocess.run(["umount", "-l", str(path)], capture_output=True)


@pytest.fixture
def full_fs(tmp_path: Path) -> Iterator[Path]:
    """A 64 KiB tmpfs filled to the last block: every write() gets ENOSPC."""
    if shutil.which("mount") is None:
        pytest.skip("no mount command")
    mnt = tmp_path / "full"
    mnt.mkdir()
    _mount("-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mnt))
    try:
        fd = os.open(mnt / "filler", os.O_WRONLY | os.O_CREAT, 0o644)
        try:
            while True:
                os.write(fd, b"\0" * 4096)
        except OSError as exc:
            assert exc.errno == errno.ENOSPC
        finally:
            os.close(fd)
        yield mnt
    finally:
        _umount(mnt)


@pytest.fixture
def read_only(tmp_path: Path) -> Iterator[tuple[Path, Path]]:
    """``(src, ro)``: ``ro`` is a read-only bind mount of the writable directory ``src``."""
    if shutil.which("mount") is None:
        pytest.skip("no mount command")
    src, ro = tmp_path / "src", tmp_path / "ro"
    src.mkdir()
    ro.mkdir()
    _mount("--bind", str(src), str(ro))
    try:
        _mount("-o", "remount,ro,bind", str(ro))
        yield src, ro
    finally:
        _umount(ro)


def test_dry_run_on_a_full_disk_is_one_line_naming_the_run_directory(full_fs: Path, tmp_path: Path) -> None:
    out = full_fs / "run"
    done = _cli("dry-run", str(SURVEY), "--out", str(out), cwd=tmp_path)
    assert done.returncode == 2
    _one_error_line(done.stderr, str(out), "No space left on device")
    assert not list(full_fs.glob("**/*.tmp"))


def test_campaign_on_a_full_disk_prints_its_results_and_leaves_no_partial_file(full_fs: Path, tmp_path: Path) -> None:
    out = full_fs / "camp"
    done = _cli("campaign", str(SURVEY), "--trials", "2", "--jobs", "1", "--json", "--out", str(out), cwd=tmp_path)
    assert done.returncode == 2
    _one_error_line(done.stderr, "campaign.json", "No space left on device")
    assert json.loads(done.stdout)["campaign"]["trials_run"] == 2  # nothing computed is lost
    assert not out.exists() or not any(out.iterdir())  # no half-written campaign.json, no .tmp


def test_transient_plot_on_a_full_disk_is_one_line(full_fs: Path, tmp_path: Path) -> None:
    done = _cli("transient", "--plot", str(full_fs / "n3.png"), cwd=tmp_path)
    assert done.returncode == 2
    _one_error_line(done.stderr, "n3.png", "No space left on device")
    assert sorted(p.name for p in full_fs.iterdir()) == ["filler"]


def test_a_read_only_file_system_is_one_line(read_only: tuple[Path, Path], tmp_path: Path) -> None:
    src, ro = read_only
    done = _cli("dry-run", str(SURVEY), "--out", str(ro / "run"), cwd=tmp_path)
    assert done.returncode == 2
    _one_error_line(done.stderr, str(ro / "run"), "Read-only file system")
    # summarize of a finished run seen through the read-only mount: refused, the run untouched
    assert _cli("dry-run", str(SURVEY), "--out", str(src / "done"), cwd=tmp_path).returncode == 0
    before = (src / "done" / "summary.json").read_bytes()
    done = _cli("summarize", str(ro / "done"), cwd=tmp_path)
    assert done.returncode == 2
    _one_error_line(done.stderr, "summary.json", "Read-only file system")
    assert (src / "done" / "summary.json").read_bytes() == before


def test_a_name_too_long_is_one_line(tmp_path: Path) -> None:
    out = tmp_path / ("x" * 300)
    done = _cli("dry-run", str(SURVEY), "--out", str(out), cwd=tmp_path)
    assert done.returncode == 2
    _one_error_line(done.stderr, "File name too long")


def test_stdout_on_a_full_device_is_one_line_and_the_run_is_kept(tmp_path: Path) -> None:
    if not Path("/dev/full").exists():
        pytest.skip("no /dev/full on this machine")
    with open("/dev/full", "w") as full:
        done = subprocess.run(
            [sys.executable, "-m", "airo_mission.cli", "dry-run", str(SURVEY), "--out", str(tmp_path / "r"), "--json"],
            cwd=tmp_path, stdout=full, stderr=subprocess.PIPE, text=True, timeout=300,
        )
    assert done.returncode != 0
    _one_error_line(done.stderr.replace("survey: completed", "").strip().splitlines()[-1] + "\n",
                    "cannot write standard output: No space left on device")
    assert json.loads((tmp_path / "r" / "summary.json").read_text())["result"] == "completed"


def _with_closed_pipe(args: list[str], cwd: Path) -> subprocess.CompletedProcess[str]:
    """The command with stdout a pipe whose reader is already gone (``| head -c0``, deterministic)."""
    r, w = os.pipe()
    os.close(r)
    try:
        return subprocess.run([sys.executable, "-m", "airo_mission.cli", *args], cwd=cwd, stdout=w,
                              stderr=subprocess.PIPE, text=True, timeout=300)
    finally:
        os.close(w)


def test_a_broken_pipe_never_turns_a_failure_into_success(tmp_path: Path) -> None:
    never = tmp_path / "never.yaml"
    never.write_text(COURSE_B.read_text().replace("threshold_deg: 1.0", "threshold_deg: 5.0"))
    aborted = _with_closed_pipe(["dry-run", str(never), "--out", str(tmp_path / "a"), "--json"], tmp_path)
    assert aborted.returncode == 1, aborted.stderr  # the real exit code survives
    assert "Traceback" not in aborted.stderr and "Exception ignored" not in aborted.stderr
    bad = tmp_path / "bad.yaml"
    bad.write_text("version: 1\nname: bad\nsteps: []\n")
    invalid = _with_closed_pipe(["validate", str(bad), "--json"], tmp_path)
    assert invalid.returncode == 2 and "Traceback" not in invalid.stderr
    ok = _with_closed_pipe(["schema"], tmp_path)
    assert ok.returncode == 141 and ok.stderr == ""  # output lost: not success either


def test_describe_os_error_names_the_path_and_the_cause() -> None:
    assert describe_os_error(PermissionError(errno.EACCES, os.strerror(errno.EACCES), "runs/x")) == (
        "runs/x: Permission denied"
    )
    assert describe_os_error(OSError(errno.EXDEV, os.strerror(errno.EXDEV), "a", None, "b")).startswith("a -> b: ")
    assert describe_os_error(OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))) == "No space left on device"


def test_schema_and_export_log_outputs_are_atomic_and_never_replace_a_device(tmp_path: Path) -> None:
    target = tmp_path / "schema.json"
    target.write_text("old\n")
    assert _cli("schema", "-o", str(target), cwd=tmp_path).returncode == 0
    assert json.loads(target.read_text())["$schema"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["schema.json"]  # no temporary file left
    done = _cli("schema", "-o", str(tmp_path), cwd=tmp_path)
    assert done.returncode == 2
    _one_error_line(done.stderr, "is a directory")
    if Path("/dev/full").exists():
        done = _cli("schema", "-o", "/dev/full", cwd=tmp_path)
        assert done.returncode == 2
        _one_error_line(done.stderr, "/dev/full", "No space left on device")
        assert Path("/dev/full").is_char_device()  # written into, never renamed over
    done = _cli("export-log", str(tmp_path / "nope"), "-o", str(tmp_path / "x.log"), cwd=tmp_path)
    assert done.returncode == 2 and not (tmp_path / "x.log").exists()
    _one_error_line(done.stderr, "frame log")
