"""Security: hostile mission files give clear errors, run no code and write nothing outside the output dir.

The hostile corpus (``tests/data/hostile/*.yaml``, plus files generated
here: over-size, node bombs, symlinks to system and device files) goes
through the real command line: ``validate`` and ``dry-run --out <tmp>/out``
in subprocesses whose working directory is a fresh temporary directory. Every
file must give exit 2 (or, for the few that are valid missions with hostile
names or paths, exit 0), no traceback, and no file anywhere but ``<tmp>/out``.
docs/security.md maps each threat to these tests.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from airo_mission.errors import AiroMissionError, ConfigError, UnknownNameError
from airo_mission.registry import BACKENDS, DETECTORS, STEPS, Registry
from airo_mission.telemetry import rebuild
from airo_mission.telemetry.run_dir import default_run_dir

HOSTILE = Path(__file__).resolve().parent / "data" / "hostile"

#: Valid missions whose hostility is in names or paths the dry-run never uses as output paths.
VALID = {
    "ansi-escape-name.yaml",
    "name-path-traversal.yaml",
}
# replay-log-dev-zero.yaml and replay-log-traversal.yaml: a replay log_path is confined to the
# mission's folder as pipe: is (issue 19), so both are refused at their log_path.
RUN_FILES = {"mission.yaml", "telemetry.csv", "events.jsonl", "summary.json", "checkpoint.json", "frames.blf",
             "observations.csv", "observations.json", "pipe.yaml", "job.json", "run.mcap"}
MARKER = "PWNED"  # every code-execution attempt in the corpus would create a file named PWNED-*

DRIVER = """\
import contextlib, io, json, sys, traceback
from airo_mission.cli import main
out = {}
for path, run_dir in json.loads(sys.argv[1]):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(["dry-run", path, "--out", run_dir])
        except SystemExit as exc:
            code = exc.code
        except BaseException:
            code, err = "escaped", io.StringIO(traceback.format_exc())
    out[path] = [code, err.getvalue()]
print(json.dumps(out))
"""


def _generated(root: Path) -> list[Path]:
    """Hostile files that are big or need the file system: made per test, not kept in git."""
    gen = root / "generated"
    gen.mkdir()
    files = []
    huge = gen / "huge-file.yaml"
    huge.write_text("version: 1\nname: huge\n" + "# padding\n" * 120_000 + "steps: []\n")
    many = gen / "many-nodes.yaml"
    many.write_text("version: 1\nname: nodes\nsteps: [" + ",".join(["0"] * 300_000) + "]\n")
    long_scalar = gen / "long-scalar.yaml"
    long_scalar.write_text("version: 1\nname: " + "x" * 900_000 + "\nsteps:\n  - straight: {distance_m: 0.1}\n")
    link_passwd = gen / "symlink-to-passwd.yaml"
    link_passwd.symlink_to("/etc/passwd")
    (gen / "zero-pipe.yaml").symlink_to("/dev/zero")
    link_pipe = gen / "pipe-symlink-to-dev-zero.yaml"
    link_pipe.write_text("version: 1\nname: l\npipe: zero-pipe.yaml\nsteps:\n  - straight: {distance_m: 0.1}\n")
    big_pipe = gen / "big.pipe.yaml"
    big_pipe.write_text("name: p\n" + "#" * (1 << 21) + "\n")
    pipe_big = gen / "pipe-too-big.yaml"
    pipe_big.write_text("version: 1\nname: b\npipe: big.pipe.yaml\nsteps:\n  - straight: {distance_m: 0.1}\n")
    files += [huge, many, long_scalar, link_passwd, link_pipe, pipe_big]
    return files


def _tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


@pytest.fixture(scope="module")
def corpus_run(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    root = tmp_path_factory.mktemp("hostile")
    cwd = root / "cwd"
    cwd.mkdir()
    files = sorted(HOSTILE.glob("*.yaml")) + _generated(root)
    before = _tree(root)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    validate = subprocess.run(
        [sys.executable, "-m", "airo_mission.cli", "validate", "--json", *map(str, files)],
        cwd=cwd, capture_output=True, text=True, timeout=120, env=env, stdin=subprocess.DEVNULL,
    )
    jobs = [(str(f), str(root / "out" / f.name)) for f in files]
    dry = subprocess.run(
        [sys.executable, "-c", DRIVER, json.dumps(jobs)],
        cwd=cwd, capture_output=True, text=True, timeout=300, env=env, stdin=subprocess.DEVNULL,
    )
    assert dry.returncode == 0, dry.stderr[-3000:]
    return {
        "root": root,
        "files": files,
        "before": before,
        "after": _tree(root),
        "validate": validate,
        "dry": json.loads(dry.stdout),
    }


def test_the_corpus_is_not_empty(corpus_run: dict) -> None:
    assert len(corpus_run["files"]) >= 40


def test_validate_gives_clear_errors_and_exit_2(corpus_run: dict) -> None:
    proc = corpus_run["validate"]
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    by_path = {f["path"]: f for f in json.loads(proc.stdout)["files"]}
    for f in corpus_run["files"]:
        entry = by_path[str(f)]
        if f.name in VALID:
            assert entry["valid"], (f.name, entry["errors"])
            continue
        assert not entry["valid"], f"{f.name} was accepted"
        assert entry["errors"] and all(e["message"] for e in entry["errors"]), f.name


def test_dry_run_gives_exit_2_and_no_traceback(corpus_run: dict) -> None:
    for f in corpus_run["files"]:
        code, stderr = corpus_run["dry"][str(f)]
        assert code != "escaped", f"{f.name}: exception escaped the CLI:\n{stderr}"
        assert "Traceback" not in stderr, f.name
        expected = 0 if f.name in VALID else 2
        assert code == expected, f"{f.name}: exit {code}, stderr: {stderr[:500]}"
        if expected == 2:
            assert f"{f}:" in stderr or f"{f.name}" in stderr or "error" in stderr, f.name


def test_nothing_is_written_outside_the_output_directory(corpus_run: dict) -> None:
    new = corpus_run["after"] - corpus_run["before"]
    outside = sorted(p for p in new if not p.startswith("out"))
    assert outside == []
    assert not any(MARKER in p for p in corpus_run["after"])
    assert not list(Path.cwd().glob(f"{MARKER}*"))
    # only the valid missions made a run directory, holding only the run's own files
    made = {p.split("/")[1] for p in new if p.count("/") >= 1}
    assert made == VALID
    for name in made:
        files = {p.name for p in (corpus_run["root"] / "out" / name).iterdir()}
        assert {"mission.yaml", "telemetry.csv", "events.jsonl", "summary.json"} <= files <= RUN_FILES


def test_the_real_entry_point_on_a_few_hostile_files(tmp_path: Path) -> None:
    for name in ("tag-python-object-apply.yaml", "billion-laughs.yaml", "step-import-path.yaml"):
        proc = subprocess.run(
            [sys.executable, "-m", "airo_mission.cli", "dry-run", str(HOSTILE / name), "--out", str(tmp_path / "o")],
            cwd=tmp_path, capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL,
        )
        assert proc.returncode == 2 and "Traceback" not in proc.stderr
        assert proc.stderr.startswith(str(HOSTILE / name) + ":"), proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == []


# ------------------------------------------------------------------ output paths


@pytest.mark.parametrize("out", ["../..", "/etc", "/dev/null", "."])
def test_out_cannot_point_at_an_existing_directory_or_file(tmp_path: Path, out: str) -> None:
    cwd = tmp_path / "a" / "b"
    cwd.mkdir(parents=True)
    (cwd / "keep.txt").write_text("x")
    mission = HOSTILE / "name-path-traversal.yaml"
    before = _tree(tmp_path)
    proc = subprocess.run(
        [sys.executable, "-m", "airo_mission.cli", "dry-run", str(mission), "--out", out],
        cwd=cwd, capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and "--out" in proc.stderr
    assert _tree(tmp_path) == before


def test_a_mission_name_cannot_steer_the_default_run_directory(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "airo_mission.cli", "dry-run", str(HOSTILE / "name-path-traversal.yaml")],
        cwd=tmp_path, capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL,
    )
    assert proc.returncode == 0, proc.stderr
    made = list((tmp_path / "runs").iterdir())
    assert len(made) == 1 and made[0].parent == tmp_path / "runs"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["runs"]
    assert not Path("/tmp/airo-hostile-escape").exists()
    for name in ("../../etc/x", "/abs/olute", "..", "a/../../b", "\x00nul"):
        path = default_run_dir(name, tmp_path / "r")
        assert path.parent == tmp_path / "r" and path.name not in ("..", ".") and "/" not in path.name


# ------------------------------------------------------------------ no code from YAML, plugins


def test_names_in_a_mission_never_import_anything(tmp_path: Path) -> None:
    code = (
        "import sys\n"
        "from airo_mission.mission.loader import check_file\n"
        f"for name in {['plugins-import-names.yaml', 'detector-import-path.yaml', 'backend-import-path.yaml', 'step-dotted-module.yaml']!r}:\n"
        f"    check_file({str(HOSTILE)!r} + '/' + name)\n"
        "print(sorted(m for m in ('antigravity', 'subprocess', 'evil_plugin') if m in sys.modules))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    imported = eval(proc.stdout)  # a list literal printed above
    assert "antigravity" not in imported and "evil_plugin" not in imported


@pytest.mark.parametrize("group", [BACKENDS, STEPS, DETECTORS])
@pytest.mark.parametrize("name", ["os:system", "subprocess.Popen", "builtins:eval", "../evil", "__class__"])
def test_registries_resolve_installed_entry_points_only(group: str, name: str) -> None:
    registry = Registry(group, "thing")
    with pytest.raises(UnknownNameError):
        registry.get(name)


def test_a_mission_naming_unknown_plugins_is_an_error() -> None:
    from airo_mission.mission.loader import check_file

    assert check_file(HOSTILE / "plugins-import-names.yaml"), "plugins: [antigravity, os:system, ...] accepted"


# ------------------------------------------------------------------ reading files outside


def test_a_pipe_path_cannot_read_files_outside_the_mission_directory(tmp_path: Path) -> None:
    secret = tmp_path / "secret.txt"
    secret.write_text("SECRET-TOKEN-4711: value\n")
    mission_dir = tmp_path / "missions"
    mission_dir.mkdir()
    (mission_dir / "m.yaml").write_text(
        "version: 1\nname: peek\npipe: ../secret.txt\nsteps:\n  - straight: {distance_m: 0.1}\n"
    )
    proc = subprocess.run(
        [sys.executable, "-m", "airo_mission.cli", "validate", str(mission_dir / "m.yaml")],
        capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 2
    assert "SECRET-TOKEN-4711" not in proc.stdout + proc.stderr


def test_a_fifo_as_pipe_path_does_not_hang(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "m.yaml").write_text("version: 1\nname: f\npipe: fifo\nsteps:\n  - straight: {distance_m: 0.1}\n")
    try:
        proc = subprocess.run(
            [sys.executable, "-m", "airo_mission.cli", "validate", str(tmp_path / "m.yaml")],
            capture_output=True, text=True, timeout=4,
        )
    except subprocess.TimeoutExpired:
        pytest.fail("validate blocked on a FIFO")
    assert proc.returncode == 2


@pytest.mark.parametrize("log", ["/dev/zero", "../../../../../../etc/passwd", "random.blf"])
def test_run_with_a_hostile_replay_log_is_a_clear_error(tmp_path: Path, log: str) -> None:
    (tmp_path / "random.blf").write_bytes(os.urandom(200_000))
    mission = tmp_path / "m.yaml"
    mission.write_text(f"version: 1\nname: r\nbackend:\n  replay: {{log_path: {log}}}\nsteps:\n"
                       "  - straight: {distance_m: 0.1}\n")
    proc = subprocess.run(
        [sys.executable, "-m", "airo_mission.cli", "run", str(mission), "--out", str(tmp_path / "out")],
        cwd=tmp_path, capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL,
    )
    # 2 (refused before the run) or 3 (the replay backend faults on open): never a traceback
    assert proc.returncode in (2, 3) and "Traceback" not in proc.stderr + proc.stdout
    assert "frame log" in proc.stderr + proc.stdout
    outside = _tree(tmp_path) - {"m.yaml", "random.blf"}
    assert all(p.startswith("out") for p in outside)


# ------------------------------------------------------------------ caps on run files (summarize)


def test_summarize_caps_what_it_reads(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "telemetry.csv").write_text("t_s,state\n" + "0.050,step0\n" * 1000)
    from airo_mission.telemetry import (
        record,  # the one run reader: its cap follows the available memory
    )

    monkeypatch.setattr(record, "_available_bytes", lambda: 4096 * 4 * 2)
    with pytest.raises(ConfigError, match="over the .* this machine can read"):
        rebuild.rebuild_summary(run_dir)
    assert issubclass(ConfigError, AiroMissionError)


def test_a_replay_log_over_a_size_cap_is_refused_before_reading(tmp_path: Path) -> None:
    from airo_mission.backends.replay.backend import ReplayBackend
    from airo_mission.errors import BackendError

    log = tmp_path / "frames.blf"
    with open(log, "wb") as fh:  # sparse: no disk is used
        fh.truncate(3 << 30)
    with pytest.raises(BackendError, match="larger than|too large"):
        ReplayBackend(log).open()


@pytest.mark.parametrize(
    "options",
    ['{interface: "os:system", channel: "touch PWNED-can"}', '{interface: "../../evil", channel: "x"}'],
)
def test_run_with_hostile_can_options_imports_nothing_and_is_a_clear_error(tmp_path: Path, options: str) -> None:
    """python-can resolves an interface name only through its own table of interfaces and entry points."""
    mission = tmp_path / "m.yaml"
    mission.write_text(f"version: 1\nname: c\nbackend:\n  can: {options}\nsteps:\n  - straight: {{distance_m: 0.1}}\n")
    proc = subprocess.run(
        [sys.executable, "-m", "airo_mission.cli", "run", str(mission), "--out", str(tmp_path / "out")],
        cwd=tmp_path, capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL,
    )
    # refused as a configuration error before anything runs: exit 2, no run directory
    assert proc.returncode == 2 and "Traceback" not in proc.stderr + proc.stdout
    assert "configuration is not usable (Unknown interface type" in proc.stderr
    assert not (tmp_path / "out").exists()
    assert not list(tmp_path.rglob(f"{MARKER}*"))
