"""Messages that say how to fix a mission (issue 16), one golden file per message.

Each ``tests/golden/NAME.yaml`` has ``NAME.expected``: exactly what
``airo-mission validate NAME.yaml`` prints, run from that directory — stdout
(errors) followed by stderr (warnings and the ``ok`` line). Files named
``warn-*`` hold only warnings: validate prints them and still exits 0. The
"Common mistakes" section of docs/mission-files.md quotes these messages;
the last test keeps it in step with the golden files.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from test_mission_corpus import validate_in

GOLDEN = Path(__file__).parent / "golden"
DOCS = Path(__file__).resolve().parent.parent / "docs" / "mission-files.md"
CASES = sorted(p.stem for p in GOLDEN.glob("*.yaml"))
_DIAGNOSTIC = re.compile(r"^(?P<file>[^:]+\.yaml):(?P<line>\d+):(?P<col>\d+): (?P<path>[\w.]+): (?P<msg>.+)$")


def _validate(name: str) -> tuple[int, str, str]:
    return validate_in(GOLDEN, name)


def test_there_is_a_golden_file_per_message() -> None:
    assert len(CASES) >= 20
    assert all((GOLDEN / f"{c}.expected").is_file() for c in CASES)


@pytest.mark.parametrize("name", CASES)
def test_golden_message(name: str) -> None:
    code, out, err = _validate(name)
    assert out + err == (GOLDEN / f"{name}.expected").read_text(encoding="utf-8")
    warnings_only = name.startswith("warn-")
    assert code == (0 if warnings_only else 2)
    assert (out == "") is warnings_only  # errors on stdout, warnings on stderr
    lines = [ln for ln in (out + err).splitlines() if not ln.endswith(("ok", "warning)", "warnings)"))]
    assert lines
    for line in lines:
        m = _DIAGNOSTIC.match(line)
        assert m is not None, line  # FILE:LINE:COL: field.path: message
        assert int(m["line"]) >= 1 and int(m["col"]) >= 1
        assert m["msg"].startswith("warning: ") is warnings_only
        assert "Input should be a valid number" not in m["msg"]


def test_common_mistakes_in_the_docs_are_the_real_messages() -> None:
    docs = DOCS.read_text(encoding="utf-8")
    section = docs.split("## Common mistakes", 1)[1].split("\n## ", 1)[0]
    for name in CASES:
        for line in (GOLDEN / f"{name}.expected").read_text(encoding="utf-8").splitlines():
            if _DIAGNOSTIC.match(line):
                assert line in section, f"{name}: {line}"
