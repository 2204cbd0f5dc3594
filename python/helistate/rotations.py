"""Vectorised rotation helpers over arrays of quaternions (docs/DESIGN.md §3 conventions).

Quaternions are scalar-last ``[x, y, z, w]``, Hamilton, body → NED; Euler angles 3-2-1.
"""

from __future__ import annotations

import numpy as np

from helistate._arrays import FloatArray


def _split(q: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    return q[..., 0], q[..., 1], q[..., 2], q[..., 3]


def multiply(a: FloatArray, b: FloatArray) -> FloatArray:
    """Hamilton product ``a ⊗ b``."""
    ax, ay, az, aw = _split(a)
    bx, by, bz, bw = _split(b)
    return np.stack(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ],
        axis=-1,
    )


def conjugate(q: FloatArray) -> FloatArray:
    """Inverse of a unit quaternion."""
    out: FloatArray = q * np.array([-1.0, -1.0, -1.0, 1.0])
    return out


def canonical(q: FloatArray) -> FloatArray:
    """Sign fixed by ``w >= 0``."""
    return np.where(q[..., 3:4] < 0.0, -q, q)


def from_euler(euler: FloatArray) -> FloatArray:
    """Quaternions of 3-2-1 Euler angles ``[roll, pitch, yaw]`` (last axis)."""
    half = 0.5 * np.asarray(euler, dtype=np.float64)
    sr, cr = np.sin(half[..., 0]), np.cos(half[..., 0])
    sp, cp = np.sin(half[..., 1]), np.cos(half[..., 1])
    sy, cy = np.sin(half[..., 2]), np.cos(half[..., 2])
    return np.stack(
        [
            cy * cp * sr - sy * sp * cr,
            cy * sp * cr + sy * cp * sr,
            sy * cp * cr - cy * sp * sr,
            cy * cp * cr + sy * sp * sr,
        ],
        axis=-1,
    )


def to_euler(q: FloatArray) -> FloatArray:
    """3-2-1 Euler angles of quaternions (last axis)."""
    x, y, z, w = _split(q)
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - x * z), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def attitude_error(q_true: FloatArray, q_est: FloatArray) -> FloatArray:
    """Local error ``δθ`` with ``q_true = q_est ⊗ δq(δθ)`` (rotation vectors, rad)."""
    d = canonical(multiply(conjugate(q_est), q_true))
    v = d[..., :3]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, d[..., 3:4])
    scale = np.divide(angle, s, out=np.full_like(s, 2.0), where=s > 1e-12)
    out: FloatArray = v * scale
    return out


def wrap(a: FloatArray) -> FloatArray:
    """Angles wrapped to (−π, π]."""
    w = np.remainder(a + np.pi, 2.0 * np.pi) - np.pi
    out: FloatArray = np.where(w <= -np.pi, w + 2.0 * np.pi, w)
    return out


def rotate(q: FloatArray, v: FloatArray) -> FloatArray:
    """Rows ``v`` rotated by the unit quaternions ``q`` ([x, y, z, w]): ``q ⊗ v ⊗ q*``, the
    body → NED map of a body → NED attitude (Hamilton convention, docs/DESIGN.md §3)."""
    u, w = q[:, :3], q[:, 3:4]
    t = 2.0 * np.cross(u, v)
    out: FloatArray = v + w * t + np.cross(u, t)
    return out
