"""Where the recorded data of ../shared/data lives, for the tests that need it: on a user's
machine without it those tests skip; under CI (CI=true) its absence is a failure."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"


def shared_data() -> Path:
    """The data folder, or a module-level skip (a failure under CI) when it is missing."""
    if not DATA.is_dir():
        if os.environ.get("CI") == "true":  # CI always has it: its absence is a failure there
            raise RuntimeError(f"CI=true but the recorded data is missing: {DATA}")
        pytest.skip(f"shared data not found at {DATA}", allow_module_level=True)
    return DATA
