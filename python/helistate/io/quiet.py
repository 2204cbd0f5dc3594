"""Quiet windows of a log: where the vehicle is still, the accelerometer's mean is gravity, so
its direction is the tilt, whatever any filter says. Comparing both estimates with it says
which one is wrong where they disagree (issue 12: the onboard attitude of a vibrating
helicopter).

A window is quiet where, over every 0.5 s around each sample, the gyro stays below 3 °/s,
ArduPilot's VIBE (:mod:`helistate.io.vibration`) below 0.1 m/s², and |f| within 0.3 m/s² of g,
for at least 2 s. Each is compared over its second half (estimates converge after motion).
The tilt from the window's mean specific force is exact for an unbiased
accelerometer; a bias b tilts it by b/g (0.1 m/s² → 0.6°), the same in every window unless the
bias moves.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy import ndimage

from helistate import rotations
from helistate._arrays import FloatArray
from helistate.io.flightlog import FlightLog, Reference
from helistate.io.pseudo import G, tilt_from_specific_force
from helistate.io.vibration import VibrationMetrics

#: Thresholds of a quiet window (module docstring).
STILL_RATE = np.radians(3.0)
STILL_VIBE = 0.1
STILL_FORCE = 0.3
SPAN = 0.5
MIN_DURATION = 2.0


def quiet_spans(log: FlightLog, m: VibrationMetrics) -> list[tuple[int, int]]:
    """Index ranges ``[start, stop)`` of the IMU samples of each quiet window."""
    if len(log.imu_t) < 2:
        return []
    n = max(1, round(SPAN / float(np.median(np.diff(log.imu_t)))))
    peak = ndimage.maximum_filter1d
    rate = peak(np.linalg.norm(log.gyro, axis=1), n)
    vibe = peak(m.vibe.max(axis=1), n)
    force = peak(np.abs(np.linalg.norm(log.accel, axis=1) - G), n)
    quiet = (rate < STILL_RATE) & (vibe < STILL_VIBE) & (force < STILL_FORCE)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], quiet.astype(np.int8), [0]])))
    t = log.imu_t
    return [
        (int(a), int(b))
        for a, b in zip(edges[::2], edges[1::2], strict=True)
        if t[b - 1] - t[a] >= MIN_DURATION
    ]


def _mean_tilt(t: FloatArray, q: FloatArray, t0: float, t1: float) -> FloatArray | None:
    k = (t >= t0) & (t <= t1)
    if not np.any(k):
        return None
    out: FloatArray = np.degrees(rotations.to_euler(q[k])[:, :2]).mean(axis=0)
    return out


def quiet_windows(
    log: FlightLog,
    m: VibrationMetrics,
    ours_t: FloatArray,
    ours_q: FloatArray,
    reference: Reference | None,
) -> list[dict[str, Any]]:
    """Per quiet window: its span (time since the log's first IMU sample), and over its
    second half the gravity tilt [deg] and our and the reference's mean roll and pitch
    minus it."""
    from helistate.replay import interpolate_quaternions

    out = []
    t0 = float(log.imu_t[0])
    for start, b in quiet_spans(log, m):
        a = (start + b) // 2
        ta, tb = float(log.imu_t[a]), float(log.imu_t[b - 1])
        gravity = np.degrees(tilt_from_specific_force(log.accel[a:b].mean(axis=0)[None])[0])
        row: dict[str, Any] = {
            "from_s": float(log.imu_t[start]) - t0,
            "to_s": tb - t0,
            "gravity_roll_pitch_deg": gravity.tolist(),
        }
        ours = _mean_tilt(ours_t, ours_q, ta, tb)
        if ours is not None:
            row["ours_minus_gravity_deg"] = (ours - gravity).tolist()
        if reference is not None:
            k = (reference.attitude_t >= ta) & (reference.attitude_t <= tb)
            if np.any(k):
                t_ref = log.imu_t[a:b]
                q_ref = interpolate_quaternions(reference.attitude_t, reference.quaternion, t_ref)
                ref = np.degrees(rotations.to_euler(q_ref)[:, :2]).mean(axis=0)
                row["autopilot_minus_gravity_deg"] = (ref - gravity).tolist()
        out.append(row)
    return out
