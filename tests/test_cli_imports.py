"""Each command imports only what it uses; a plugin's import error of any kind disables only it;
Ctrl-C during start-up is a stop, not a traceback.

Behaviour, not timing: every check runs the real command line in a child
process and looks at what it imported (``sys.modules`` after the command), what
it printed and how it exited.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from child_signals import default_sigint

from airo_mission.cli import COMMANDS, build_parser

REPO = Path(__file__).resolve().parent.parent
#: what validate, schema, graph and --help must never import
HEAVY = ("scipy", "matplotlib", "can", "cantools", "mcap", "rich", "jinja2", "starlette", "optuna", "dask")

_PROBE = textwrap.dedent("""
    import contextlib, io, json, sys
    from airo_mission.cli import main
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(io.StringIO()):
        try:
            code = main(sys.argv[1:])
        except SystemExit as exc:  # --help
            code = exc.code
    print(json.dumps({"code": code, "modules": sorted(sys.modules)}))
""")


def _imported(*args: str, cwd: Path = REPO) -> tuple[int, set[str]]:
    proc = subprocess.run([sys.executable, "-c", _PROBE, *args], cwd=cwd, capture_output=True, text=True,
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout.splitlines()[-1])
    tops = {name.partition(".")[0] for name in doc["modules"]}
    return doc["code"], tops


@pytest.mark.parametrize("args", [
    ("--help",),
    ("validate", "missions/course-D.yaml"),
    ("validate", *sorted(str(p.relative_to(REPO)) for p in (REPO / "missions").rglob("*.yaml"))),
    ("schema",),
    ("graph", "missions/course-D.yaml"),
], ids=lambda a: " ".join(a))
def test_light_commands_import_no_heavy_module(args: tuple[str, ...]) -> None:
    code, tops = _imported(*args)
    assert code == 0
    assert not tops & set(HEAVY), f"{' '.join(args)} imported {sorted(tops & set(HEAVY))}"


def test_validating_a_can_or_replay_mission_imports_no_can_stack(tmp_path: Path) -> None:
    text = (REPO / "missions" / "course-D.yaml").read_text(encoding="utf-8")
    can = tmp_path / "can.yaml"
    can.write_text(text.replace("  sim: {seed: 4}", "  can: {interface: virtual, channel: bench}"), encoding="utf-8")
    (tmp_path / "frames.blf").write_bytes(b"")
    replay = tmp_path / "replay.yaml"
    replay.write_text(text.replace("  sim: {seed: 4}", "  replay: {log_path: frames.blf}"), encoding="utf-8")
    code, tops = _imported("validate", str(can), str(replay), cwd=tmp_path)
    assert code == 0
    assert not tops & set(HEAVY)


def test_dry_run_imports_the_simulator_but_no_can_stack_plotting_or_scipy(tmp_path: Path) -> None:
    code, tops = _imported("dry-run", str(REPO / "missions/course-D.yaml"), "--quiet", "--out",
                           str(tmp_path / "run"), cwd=tmp_path)
    assert code == 0
    assert "mcap" in tops  # it did run and record: the probe sees what a command imports
    # nor rich: without a terminal (--quiet) there is no live view to draw
    assert not tops & {"can", "cantools", "matplotlib", "scipy", "starlette", "optuna", "dask", "jinja2", "rich"}


def test_help_lines_match_each_command_module() -> None:
    # --help lists the commands without importing them: its lines must be the modules' own
    full = build_parser()
    sub = next(a for a in full._actions if a.dest == "command")
    own = {action.dest: action.help for action in sub._choices_actions}  # type: ignore[attr-defined]
    assert own == {name: help_text for name, _module, help_text in COMMANDS}
    assert list(own) == [name for name, _m, _h in COMMANDS]


def test_a_mistyped_command_lists_every_command_without_importing_them() -> None:
    proc = subprocess.run([sys.executable, "-m", "airo_mission.cli", "validat", "x.yaml"], cwd=REPO,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "invalid choice: 'validat'" in proc.stderr and "'dry-run'" in proc.stderr
    assert "Traceback" not in proc.stderr


# ------------------------------------------------------------------ plugin import errors

_PLUGINS = {
    # module source, as a plugin might have it
    "exits": "import sys\nsys.exit(0)\n",
    "interrupts": "raise KeyboardInterrupt\n",
    "raises": "raise RuntimeError('no licence server')\n",
    "syntax": "def broken(:\n",
}


def _install_plugins(site: Path) -> None:
    """Real distributions on ``sys.path``: each with a dist-info and a detector entry point."""
    for name, source in _PLUGINS.items():
        (site / f"airo_bad_{name}.py").write_text(source, encoding="utf-8")
        info = site / f"airo_bad_{name}-0.1.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: airo-bad-{name}\nVersion: 0.1\n",
                                       encoding="utf-8")
        (info / "entry_points.txt").write_text(
            f"[airo_mission.detectors]\nbad_{name} = airo_bad_{name}:Detector\n", encoding="utf-8")


def _env(site: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(site), str(REPO), os.environ.get("PYTHONPATH", "")])}


def _mission(tmp_path: Path, detector: str, plugin: str) -> Path:
    text = (REPO / "missions" / "course-D.yaml").read_text(encoding="utf-8")
    text = text.replace("detector: {moving_average: {threshold_deg: 1.0, min_samples: 10}}",
                        f"detector: {{{detector}: {{}}}}")
    text = text.replace("robot: airo-5.2\n", f"robot: airo-5.2\nplugins: [{plugin}]\n")
    path = tmp_path / f"{detector}.yaml"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("kind", sorted(_PLUGINS))
def test_a_plugin_that_fails_to_import_in_any_way_disables_only_itself(tmp_path: Path, kind: str) -> None:
    site = tmp_path / "site"
    site.mkdir()
    _install_plugins(site)
    mission = _mission(tmp_path, f"bad_{kind}", f"airo-bad-{kind}")
    for command in (["validate"], ["dry-run", "--quiet", "--out", str(tmp_path / "run")]):
        proc = subprocess.run([sys.executable, "-m", "airo_mission.cli", *command, str(mission)], cwd=tmp_path,
                              env=_env(site), capture_output=True, text=True, timeout=120)
        out = proc.stdout + proc.stderr
        assert proc.returncode == 2, (command, out)
        assert "Traceback" not in out
        assert f"detector 'bad_{kind}' (airo_bad_{kind}:Detector) failed to load" in out
        assert not (tmp_path / "run").exists()
    # the other missions are untouched by the broken plugins
    ok = subprocess.run([sys.executable, "-m", "airo_mission.cli", "validate", str(REPO / "missions/course-D.yaml")],
                        cwd=tmp_path, env=_env(site), capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0, ok.stdout + ok.stderr


def test_a_plugin_calling_sys_exit_says_so(tmp_path: Path) -> None:
    site = tmp_path / "site"
    site.mkdir()
    _install_plugins(site)
    proc = subprocess.run([sys.executable, "-m", "airo_mission.cli", "validate",
                           str(_mission(tmp_path, "bad_exits", "airo-bad-exits"))],
                          cwd=tmp_path, env=_env(site), capture_output=True, text=True, timeout=120)
    assert "SystemExit: exit(0) on import" in proc.stdout


# ------------------------------------------------------------------ Ctrl-C during start-up



_INTERRUPTED_IMPORT = textwrap.dedent("""
    import importlib, os, signal, sys
    import airo_mission.cli as cli
    real = importlib.import_module
    def import_module(name, *a):
        if name.startswith("airo_mission.commands."):
            os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C while the command's module loads
        return real(name, *a)
    importlib.import_module = import_module
    sys.exit(cli.main(sys.argv[1:]))
""")


@pytest.mark.parametrize("command", [["validate", "missions/course-D.yaml"],
                                     ["dry-run", "missions/course-D.yaml", "--quiet"]])
def test_ctrl_c_while_the_command_loads_is_a_stop_not_a_traceback(command: list[str], tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, "-c", _INTERRUPTED_IMPORT, *command], cwd=REPO,
                          capture_output=True, text=True, timeout=120, preexec_fn=default_sigint)
    assert proc.returncode == 130, proc.stderr
    assert "Traceback" not in proc.stderr
    assert proc.stderr.strip() == "airo-mission: error: interrupted while starting"


# ------------------------------------------------------------------ before the boundary

def test_what_runs_before_the_error_boundary_is_small_and_help_scans_no_metadata() -> None:
    # a Ctrl-C lands inside main()'s boundary unless it comes while the package and cli module load:
    # those import no importlib.metadata (~40 ms), and --help needs none either
    probe = ("import sys, airo_mission.cli as cli; before = 'importlib.metadata' in sys.modules; "
             "import contextlib, io\n"
             "with contextlib.redirect_stdout(io.StringIO()):\n"
             "    try: cli.main(['--help'])\n"
             "    except SystemExit: pass\n"
             "print(before, 'importlib.metadata' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", probe], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert proc.stdout.split() == ["False", "False"], proc.stdout + proc.stderr


def test_version_is_read_when_asked() -> None:
    from importlib.metadata import version

    proc = subprocess.run([sys.executable, "-m", "airo_mission.cli", "--version"], cwd=REPO, capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 0
    assert proc.stdout == f"airo-mission {version('airo-mission')}\n"


@pytest.mark.parametrize("group", ["airo_mission.backend_options", "airo_mission.backends"])
def test_every_registered_entry_point_loads_as_a_process_first_import(group: str) -> None:
    """A plugin host (or ``validate``'s registry) may load a backend's ``Options`` before anything else of
    the package: each entry point must load in a fresh interpreter with nothing imported before it (a
    circular import through the ``mission`` package once made the built-ins' ``Options`` fail there)."""
    from importlib.metadata import entry_points

    names = [ep.value for ep in entry_points(group=group) if ep.value.startswith("airo_mission.")]
    assert names, group
    for value in names:
        module, _, attr = value.partition(":")
        probe = f"import importlib; getattr(importlib.import_module({module!r}), {attr!r})"
        done = subprocess.run([sys.executable, "-c", probe], cwd=REPO, capture_output=True, text=True,
                              timeout=120)
        assert done.returncode == 0, (value, done.stderr[-2000:])
