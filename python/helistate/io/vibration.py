"""Vibration and clipping of a log's IMU, measured as the autopilots measure them, and judged
against the thresholds their users know.

* ``vibe``: ArduPilot's ``VIBE`` from the raw specific force, per body axis: the specific force
  minus its 5 Hz low-pass (the "floor"), squared, low-passed at 2 Hz, square-rooted [m/s²]
  (``AP_InertialSensor::calc_vibration_and_clipping``, its ``ACCEL_VIBE_FLOOR_FILT_HZ`` and
  ``ACCEL_VIBE_FILT_HZ``). ArduPilot's guide (Measuring Vibration): below 30 m/s² is normally
  acceptable, above 60 m/s² often gives problems with position or altitude hold.
* ``accel_metric`` and ``gyro_metric``: PX4's ``vehicle_imu_status`` metrics, an exponential
  average (0.99 / 0.01 per sample) of the change of the sample from the previous one, |Δf| [m/s²]
  and |Δω| [rad/s] (``VehicleIMU``). They depend on the sample rate; the thresholds are
  ArduPilot's, for ``vibe``.
* Clipping: from the log's per-sample flags (PX4 ``sensor_combined.accelerometer_clipping``) and
  from the autopilot's own counter (PX4 ``vehicle_imu_status.accel_clipping``, ArduPilot
  ``VIBE.Clip``).

The first-order sections are ``y += α (x − y)`` with ``α = Δt / (Δt + 1/(2π f_c))``, as
ArduPilot's ``LowPassFilter``, run by SciPy's ``lfilter`` on the median sample interval.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import signal

from helistate._arrays import FloatArray
from helistate.io.flightlog import FlightLog

#: ArduPilot's guide: normally acceptable below, often trouble above [m/s²].
VIBE_FINE = 30.0
VIBE_TROUBLE = 60.0
#: ArduPilot's vibration filters [Hz].
FLOOR_CUTOFF = 5.0
VIBE_CUTOFF = 2.0
#: PX4's metric average: 0.99 · previous + 0.01 · new.
PX4_WEIGHT = 0.01


@dataclass(frozen=True)
class VibrationMetrics:
    """Vibration of a log's IMU over time (see the module docstring)."""

    t: FloatArray
    vibe: FloatArray  # (N, 3) [m/s²]
    accel_metric: FloatArray  # (N,) [m/s²]
    gyro_metric: FloatArray  # (N,) [rad/s]


def _low_pass(x: FloatArray, dt: float, cutoff: float) -> FloatArray:
    """First-order low-pass along axis 0, started at the first sample."""
    alpha = dt / (dt + 1.0 / (2.0 * np.pi * cutoff))
    b, a = [alpha], [1.0, alpha - 1.0]
    zi = signal.lfilter_zi(b, a)
    shape = (1,) * (x.ndim - 1)
    init = zi.reshape(1, *shape) * x[:1]
    y, _ = signal.lfilter(b, a, x, axis=0, zi=init)
    out: FloatArray = y
    return out


def _ema_of_change(x: FloatArray) -> FloatArray:
    """PX4's metric: the 0.99/0.01 average of |x_k − x_(k−1)| (rows)."""
    step = np.linalg.norm(np.diff(x, axis=0, prepend=x[:1]), axis=1)
    y, _ = signal.lfilter([PX4_WEIGHT], [1.0, PX4_WEIGHT - 1.0], step, zi=[0.0])
    out: FloatArray = y
    return out


def vibration_metrics(t: FloatArray, accel: FloatArray, gyro: FloatArray) -> VibrationMetrics:
    """The metrics of the module docstring for IMU samples at times ``t``."""
    if len(t) < 2:
        raise ValueError(f"imu_t: {len(t)} samples; the vibration metrics need at least 2")
    dt = float(np.median(np.diff(t)))
    floor = _low_pass(accel, dt, FLOOR_CUTOFF)
    vibe = np.sqrt(_low_pass((accel - floor) ** 2, dt, VIBE_CUTOFF))
    return VibrationMetrics(t, vibe, _ema_of_change(accel), _ema_of_change(gyro))


def verdict(peak: float) -> str:
    """ArduPilot's guide's words for a ``vibe`` level [m/s²]."""
    if peak < VIBE_FINE:
        return "fine"
    if peak <= VIBE_TROUBLE:
        return "high: check the IMU's mounting"
    return "trouble: expect position and altitude hold problems"


def vibration_summary(log: FlightLog, m: VibrationMetrics) -> dict[str, Any]:
    """What ``replay.json`` says about vibration and clipping: per axis the median and peak
    ``vibe`` and the time above the thresholds, the verdict on the worst axis, the clipped
    samples per axis (where the log flags them) and the autopilot's own metric and count."""
    axes = ("x", "y", "z")
    duration = max(float(m.t[-1] - m.t[0]), 1e-9)
    dt = np.diff(m.t, append=m.t[-1])
    out: dict[str, Any] = {
        "vibe_median_m_s2": {a: float(np.median(m.vibe[:, i])) for i, a in enumerate(axes)},
        "vibe_peak_m_s2": {a: float(np.max(m.vibe[:, i])) for i, a in enumerate(axes)},
        "time_above_30_s": float(np.sum(dt[m.vibe.max(axis=1) > VIBE_FINE])),
        "time_above_60_s": float(np.sum(dt[m.vibe.max(axis=1) > VIBE_TROUBLE])),
        "px4_accel_metric_median_m_s2": float(np.median(m.accel_metric)),
        "px4_gyro_metric_median_rad_s": float(np.median(m.gyro_metric)),
        "duration_s": duration,
    }
    worst = max(out["vibe_peak_m_s2"].values())
    out["verdict"] = verdict(worst)
    if log.accel_clipped is not None:
        out["clipped_samples"] = {
            a: int(np.sum(log.accel_clipped[:, i])) for i, a in enumerate(axes)
        }
    if log.vibration is not None and len(log.vibration.t):
        v = log.vibration
        out["logged"] = {
            "source": v.source,
            "metric_peak": float(np.max(v.metric)),
            "clips": float(v.clips[-1] - v.clips[0]),
        }
    return out


def vibration_warnings(summary: dict[str, Any]) -> list[str]:
    """Sentences for the replay's warnings: vibration over the thresholds, clipping."""
    out = []
    worst = max(summary["vibe_peak_m_s2"].items(), key=lambda kv: kv[1])
    if worst[1] >= VIBE_FINE:
        out.append(
            f"vibration on {worst[0]} peaks at {worst[1]:.0f} m/s² "
            f"({summary['time_above_30_s']:.1f} s above {VIBE_FINE:g}, "
            f"{summary['time_above_60_s']:.1f} s above {VIBE_TROUBLE:g}): {summary['verdict']}"
        )
    clipped = summary.get("clipped_samples", {})
    if any(clipped.values()):
        axes = ", ".join(f"{n} on {a}" for a, n in clipped.items() if n)
        out.append(
            f"the accelerometer clipped ({axes} samples): those axes got inflated noise and "
            "no bias learning, and their windows gave no inclinometer samples"
        )
    logged = summary.get("logged")
    if logged and logged["clips"] > 0 and not any(clipped.values()):
        out.append(
            f"{logged['source']} counted {logged['clips']:.0f} accelerometer clips that the "
            "log does not flag per sample: the filter could not tell which samples they were"
        )
    return out
