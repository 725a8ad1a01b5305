"""Shared test helpers: the repository root and the real fixtures beside the clone."""

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
FIXTURE = SHARED / "fixtures" / "scannet_sun3d_studyroom"


@pytest.fixture(scope="session")
def fixture_dir() -> Path:
    """The real SUN3D scene in ScanNet's layouts (``export/`` and ``sens/``)."""
    if not FIXTURE.is_dir():
        pytest.fail(f"the shared fixtures are missing: expected {FIXTURE} beside the clone")
    return FIXTURE
