from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def scenarios():
    """The repository's shipped scenario files."""
    return REPO / "scenarios"
