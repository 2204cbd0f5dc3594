"""The vectorised helpers against SciPy's Rotation (test-only oracle; SciPy is scalar-last)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from helistate import rotations


def test_euler_conventions_match_scipy_zyx() -> None:
    rng = np.random.default_rng(0)
    e = np.column_stack(
        [rng.uniform(-3, 3, 200), rng.uniform(-1.5, 1.5, 200), rng.uniform(-3, 3, 200)]
    )
    q = rotations.from_euler(e)
    # R = Rz(yaw) Ry(pitch) Rx(roll) is SciPy's intrinsic "ZYX" with angles [yaw, pitch, roll].
    ref = Rotation.from_euler("ZYX", e[:, ::-1]).as_quat()
    assert np.allclose(rotations.canonical(q), rotations.canonical(ref), atol=1e-12)
    assert np.allclose(rotations.to_euler(q), e, atol=1e-9)


def test_product_and_error_match_scipy() -> None:
    a = Rotation.random(100, random_state=1)
    b = Rotation.random(100, random_state=2)
    ab = rotations.multiply(a.as_quat(), b.as_quat())
    assert np.allclose(rotations.canonical(ab), rotations.canonical((a * b).as_quat()), atol=1e-12)
    d = rotations.attitude_error((a * b).as_quat(), a.as_quat())
    assert np.allclose(d, b.as_rotvec(), atol=1e-9)
