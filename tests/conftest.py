"""Shared fixtures: a seeded synthetic recording (exact truth) used by several tests."""

from __future__ import annotations

import pytest

import helistate


@pytest.fixture(scope="session")
def recording() -> helistate.SyntheticAttitude:
    return helistate.synthetic_attitude(seed=3, duration=60.0)
