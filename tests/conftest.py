"""Shared test configuration."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parent.parent
MISSIONS_DIR = REPO_ROOT / "missions"


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line("markers", "slow: real-time or many-trial tests (still run in CI)")


@pytest.fixture
def repo_root() -> Path:
    return REPO_ROOT
