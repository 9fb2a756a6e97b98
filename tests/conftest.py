"""Shared fixtures. ``shared_data`` finds ../shared/data (relative to the repository) and skips with a
visible reason when absent."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _find_shared_data() -> Path | None:
    env = os.environ.get("SPLATVIEW_SHARED_DATA")
    cands = [Path(env)] if env else []
    cands += [REPO.parent / "shared" / "data", REPO / ".." / "shared" / "data"]
    for c in cands:
        if c.is_dir() and (c / "README.md").exists():
            return c.resolve()
    return None


@pytest.fixture(scope="session")
def shared_data() -> Path:
    d = _find_shared_data()
    if d is None:
        pytest.skip("real data folder ../shared/data not found (set SPLATVIEW_SHARED_DATA)")
    return d


def pytest_addoption(parser):
    parser.addoption("--regenerate-golden", action="store_true", default=False,
                     help="rewrite golden images under tests/render/golden instead of comparing")


@pytest.fixture(scope="session")
def regenerate_golden(request) -> bool:
    return bool(request.config.getoption("--regenerate-golden"))
