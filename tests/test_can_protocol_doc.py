"""docs/can-protocol.md describes the shipped DBC: its tables are parsed and checked against it."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from airo_mission.backends.can.protocol import load_database

DOC = Path(__file__).resolve().parents[1] / "docs" / "can-protocol.md"


def _rows(lines: list[str]) -> list[list[str]]:
    rows = []
    for line in lines:
        if not line.startswith("|"):
            if rows:
                break
            continue
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if all(set(c) <= {"-", ":"} for c in cells):
            continue
        rows.append(cells)
    return rows


def _sections(text: str) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    current = None
    for line in text.splitlines():
        heading = re.match(r"^#{2,3} (.+)$", line)
        if heading:
            current = heading.group(1).strip()
            out[current] = []
        elif current is not None:
            out[current].append(line)
    return out


@pytest.fixture(scope="module")
def sections() -> dict[str, list[str]]:
    return _sections(DOC.read_text(encoding="utf-8"))


def test_message_table_matches_dbc(sections: dict[str, list[str]]) -> None:
    db = load_database()
    header, *rows = _rows(sections["Messages"])
    assert header[:5] == ["id", "name", "sender", "length", "cycle ms"]
    documented = {int(r[0], 16): r for r in rows}
    assert set(documented) == {m.frame_id for m in db.messages}
    for fid, (_, name, sender, length, cycle, _purpose) in documented.items():
        m = db.get_message_by_frame_id(fid)
        cycle_ms = None if cycle == "—" else int(cycle)  # an event message has no cycle
        assert (name, [sender], int(length), cycle_ms) == (m.name, m.senders, m.length, m.cycle_time)


def test_signal_tables_match_dbc(sections: dict[str, list[str]]) -> None:
    db = load_database()
    seen = set()
    for m in db.messages:
        title = f"{m.name} (0x{m.frame_id:03X})"
        assert title in sections, f"docs/can-protocol.md has no section '{title}'"
        header, *rows = _rows(sections[title])
        assert header == ["signal", "start", "length", "signed", "factor", "offset", "min", "max", "unit"]
        documented = {r[0]: r for r in rows}
        assert set(documented) == {s.name for s in m.signals}, m.name
        for s in m.signals:
            _, start, length, signed, factor, offset, lo, hi, unit = documented[s.name]
            assert int(start) == s.start and int(length) == s.length, s.name
            assert (signed == "yes") == s.is_signed, s.name
            assert float(factor) == pytest.approx(s.scale) and float(offset) == pytest.approx(s.offset)
            assert float(lo) == pytest.approx(s.minimum) and float(hi) == pytest.approx(s.maximum), s.name
            assert unit == (s.unit or ""), s.name
        seen.add(m.name)
    assert len(seen) == len(db.messages)


def test_doc_names_the_crc(sections: dict[str, list[str]]) -> None:
    text = DOC.read_text(encoding="utf-8")
    assert "SAE J1850" in text and "0x1D" in text and "0x4B" in text
