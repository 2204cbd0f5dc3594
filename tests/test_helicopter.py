"""The helicopter testbed through Python (physics checks live in the Rust tests)."""

from __future__ import annotations

import numpy as np
import pytest

import helistate


def test_load_trim_linearize_simulate() -> None:
    h = helistate.Helicopter.load("a109")
    assert h.name == "Agusta A109"
    t = h.trim(airspeed=20.0)
    assert t.residual < 1e-9 and 0.1 < t.theta0 < 0.25
    a, b = h.linearize(t)
    assert a.shape == (9, 9) and b.shape == (9, 4)
    u = np.tile(t.controls, (200, 1))
    x = h.simulate_open_loop(t, u, dt=0.005)
    assert x.shape == (201, 13)
    # Trimmed: one second later the body velocity has barely changed.
    assert np.allclose(x[-1, 3:6], x[0, 3:6], atol=0.05)
    assert np.isclose(x[-1, 0], 20.0, rtol=1e-3)  # flew 20 m north


def test_bad_inputs() -> None:
    with pytest.raises(ValueError, match="neither a built-in"):
        helistate.Helicopter.load("bell407")
    h = helistate.Helicopter.load("xcell")
    t = h.trim()
    with pytest.raises(ValueError, match="dt"):
        h.simulate_open_loop(t, np.zeros((3, 4)), dt=1.0)
    with pytest.raises(ValueError, match="controls"):
        h.simulate_open_loop(t, np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"controls\[1\]"):
        h.simulate_open_loop(t, np.array([[0, 0, 0, 0], [0, np.nan, 0, 0]], dtype=float))
