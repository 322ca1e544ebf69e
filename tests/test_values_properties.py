"""Property tests (hypothesis) of the command-line values, the bounded readers and the printable helper.

The same properties the atheris targets ``fuzz/fuzz_cli_values.py`` and
``fuzz/fuzz_run_dir.py`` check, run in the suite on generated input.
"""

from __future__ import annotations

import json
import sys
import unicodedata
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from airo_mission.bounded_io import Limits, RunFileError, read_csv, read_json, read_jsonl
from airo_mission.printable import printable

FUZZ_DIR = Path(__file__).resolve().parent.parent / "fuzz"
if str(FUZZ_DIR) not in sys.path:
    sys.path.insert(0, str(FUZZ_DIR))

import fuzz_cli_values  # noqa: E402
import fuzz_run_dir  # noqa: E402

_KEYS = st.sampled_from(["threshold_deg", "threshold_sigma", "min_samples", "window", "x", " ", ""])
_VALUES = st.one_of(
    st.sampled_from(["inf", "-inf", "nan", "1e999", "", "true", "1e300", "-1", "0x10", "9" * 80]),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.text(max_size=12),
)
_DETECTOR_SPECS = st.builds(
    lambda name, items, sep: name + sep + ",".join(f"{k}={v}" for k, v in items),
    st.sampled_from(["moving_average", "cusum", "", " x "]),
    st.lists(st.tuples(_KEYS, _VALUES), max_size=4),
    st.sampled_from([":", "", "::"]),
)
_SET_ITEMS = st.builds(
    lambda name, value: f"{name}={value}",
    st.sampled_from(["spring_stiffness_nm_per_deg", "rubber_exponent", "link4_mass_kg", "gamma_deg",
                     "middle_joint_min_deg", "psi2_sigma_deg", "nonsense"]),
    _VALUES,
)


@settings(max_examples=300, deadline=None)
@given(st.one_of(_DETECTOR_SPECS, st.text(max_size=60)))
def test_detector_specs_parse_or_give_a_project_error(spec: str) -> None:
    fuzz_cli_values.test_one_input(b"\x00" + spec.encode("utf-8", "surrogateescape"))


@settings(max_examples=300, deadline=None)
@given(st.one_of(_SET_ITEMS, st.text(max_size=60)), st.integers(1, 2))
def test_set_and_sweep_values_are_finite_and_in_range_or_refused(item: str, mode: int) -> None:
    fuzz_cli_values.test_one_input(bytes([mode]) + item.encode("utf-8", "surrogateescape"))


@settings(max_examples=200, deadline=None)
@given(st.one_of(st.integers().map(str), st.text(max_size=30)))
def test_seeds_are_in_range_or_refused(text: str) -> None:
    fuzz_cli_values.test_one_input(b"\x03" + text.encode("utf-8", "surrogateescape"))


_JSONISH = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(), st.floats(allow_nan=False, allow_infinity=False),
              st.text(max_size=8)),
    lambda children: st.one_of(st.lists(children, max_size=3), st.dictionaries(st.text(max_size=5), children,
                                                                                max_size=3)),
    max_leaves=20,
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(doc=_JSONISH)
def test_bounded_json_reads_back_what_json_wrote(tmp_path: Path, doc: object) -> None:
    path = tmp_path / "d.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    assert read_json(path) == doc
    lines = tmp_path / "e.jsonl"
    lines.write_text(json.dumps(doc) + "\n" + json.dumps(doc) + "\n", encoding="utf-8")
    assert read_jsonl(lines) == ([doc, doc], 0)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=400))
def test_any_bytes_as_any_run_file_give_only_run_file_errors(data: bytes) -> None:
    fuzz_run_dir.test_one_input(data)


def test_bounded_readers_name_file_and_line(tmp_path: Path) -> None:
    events = tmp_path / "events.jsonl"
    events.write_bytes(b'{"event": "a"}\n{"event": "b", "x": ' + b"[" * 70 + b"]" * 70 + b"}\n{\"torn\"")
    with pytest.raises(RunFileError, match=r"events.jsonl:2: nesting deeper than 64"):
        read_jsonl(events)
    events.write_bytes(b'{"event": "a"}\n{"event": ')
    assert read_jsonl(events) == ([{"event": "a"}], 1)  # a torn last line is dropped, not an error
    csv_file = tmp_path / "telemetry.csv"
    csv_file.write_bytes(b"t_s,state\n0.05,ok\n0.10,\xff\n")
    with pytest.raises(RunFileError, match=r"telemetry.csv:3: bytes that are not UTF-8"):
        read_csv(csv_file)
    big = tmp_path / "summary.json"
    big.write_text("[" + "1," * 2000 + "1]")
    with pytest.raises(RunFileError, match="over the cap"):
        read_json(big, Limits(max_bytes=1000))
    with pytest.raises(RunFileError, match="not a regular file"):
        read_json(Path("/dev/zero"))


@given(st.text(max_size=40))
def test_printable_is_one_inert_line(text: str) -> None:
    out = printable(text)
    assert "\n" not in out and "\r" not in out and "\x1b" not in out
    assert not any(unicodedata.category(ch) in ("Cc", "Cf", "Zl", "Zp") for ch in out)
    if text.isprintable():
        assert out == text  # ordinary names print unchanged
