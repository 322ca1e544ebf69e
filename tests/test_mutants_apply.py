"""bench/mutants.py stays meaningful: every mutant's line is still in the code it mutates.

A refactor that rewrites a mutated line would otherwise turn its mutant into
"NOT APPLICABLE" and the check it stands for (a delayed trigger, swapped
columns, a bypassed filter) would silently stop being made.
"""

from __future__ import annotations

import pytest
from bench_helpers import load_bench

mutants = load_bench("mutants")


@pytest.mark.parametrize("name", sorted(mutants.MUTANTS))
def test_each_mutant_changes_exactly_one_place_in_its_file(name: str) -> None:
    rel, text, replacement = mutants.MUTANTS[name]
    source = (mutants.PKG / rel).read_text(encoding="utf-8")
    assert source.count(text) == 1, f"{name}: its line is not (or not once) in airo_mission/{rel}"
    assert replacement != text
