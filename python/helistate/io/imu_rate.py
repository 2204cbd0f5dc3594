"""How fast a log must hold its IMU for a replay to mean something.

A log that records the IMU at a low rate keeps one sample per logging period, not the
integral over it: the motion between samples is lost to the strapdown integration (coning,
and a rate that changed between two samples). ``benchmarks/imu_rate.py`` measured the
attitude error this costs, replaying a manoeuvring synthetic flight (:data:`MANOEUVRING`)
logged at each rate against its truth; :data:`EXPECTED_ERROR_DEG` holds its result, and
:func:`check_imu_rate` turns it into a warning or a refusal.
"""

from __future__ import annotations

import numpy as np

from helistate._arrays import FloatArray

#: The study's flight: the synthetic trajectory "manoeuvring" (the lively recording's motion
#: with roll ±30° at 0.4 Hz, pitch ±20° at 0.25 Hz, yaw ±90° at 0.03 Hz: up to 75°/s).
MANOEUVRING = "manoeuvring"

#: The study's result (``benchmarks/imu_rate.py``, 5 seeds, 60 s each): logged IMU rate [Hz],
#: tilt error [deg] (the worse of roll and pitch RMS, mean over the seeds) and yaw RMS [deg].
EXPECTED_ERROR_DEG: tuple[tuple[float, float, float], ...] = (
    (8.0, 5.04, 19.25),
    (10.0, 5.17, 12.46),
    (12.5, 3.32, 12.62),
    (16.0, 1.83, 4.90),
    (20.0, 1.85, 5.40),
    (25.0, 1.12, 2.82),
    (33.3, 1.12, 3.14),
    (50.0, 0.95, 2.03),
    (100.0, 0.91, 1.91),
    (200.0, 0.88, 1.74),
    (400.0, 0.88, 1.79),
)

#: Below this rate [Hz] a replay of point-sampled IMU records is refused: at 10 Hz the study
#: is already 5° off in tilt and 12° in yaw, and below it the integration loses the attitude
#: (19° yaw at 8 Hz, 33° on one seed).
MIN_IMU_RATE = 10.0
#: Below this rate [Hz] a replay warns with the study's error at the log's rate: from 50 Hz
#: up the error is within 15 % of the 400 Hz one.
WARN_IMU_RATE = 50.0


#: How far [fraction] below a threshold a measured rate may read and still be at it.
RATE_TOLERANCE = 0.01


class ImuRateError(ValueError):
    """A log whose IMU is recorded too slowly for a replay to mean anything."""


def logged_rate(t: FloatArray) -> float:
    """The median sample rate [Hz] of stamps ``t``."""
    return 1.0 / float(np.median(np.diff(t))) if len(t) > 1 else 0.0


def expected_error(rate: float) -> tuple[float, float]:
    """The study's tilt and yaw RMS error [deg] at ``rate`` [Hz], interpolated in log-rate
    (the end values beyond the table)."""
    table = np.array(EXPECTED_ERROR_DEG)
    x = np.log(table[:, 0])
    r = np.log(max(rate, 1e-9))
    return float(np.interp(r, x, table[:, 1])), float(np.interp(r, x, table[:, 2]))


def check_imu_rate(t: FloatArray, integrated: bool, source: str = "the log") -> str | None:
    """A warning for an IMU logged at ``t`` below :data:`WARN_IMU_RATE` (``None`` at or
    above it, or for ``integrated`` records: delta angles and velocities keep the motion
    between samples); :class:`ImuRateError` below :data:`MIN_IMU_RATE`."""
    rate = logged_rate(t)
    # A logger's nominal rate reads a little low from millisecond stamps (49.99 for 50 Hz).
    if integrated or rate >= WARN_IMU_RATE * (1 - RATE_TOLERANCE):
        return None
    tilt, yaw = expected_error(rate)
    floor_tilt, floor_yaw = expected_error(EXPECTED_ERROR_DEG[-1][0])
    if rate < MIN_IMU_RATE * (1 - RATE_TOLERANCE):
        raise ImuRateError(
            f"{source}: IMU logged at {rate:.1f} Hz, below the {MIN_IMU_RATE:g} Hz a replay "
            "needs (one sample per period: the motion between samples is lost); log the IMU "
            "faster (ArduPilot: the IMT or batch-sampler messages; PX4: a high-rate logging "
            "profile)"
        )
    return (
        f"IMU logged at {rate:.1f} Hz (one sample per period, below {WARN_IMU_RATE:g} Hz): in "
        f"a manoeuvring flight (up to 75°/s) the attitude error expected at this rate is about "
        f"{tilt:.1f}° tilt and {yaw:.1f}° yaw RMS, against {floor_tilt:.1f}° and "
        f"{floor_yaw:.1f}° at {EXPECTED_ERROR_DEG[-1][0]:g} Hz (benchmarks/imu_rate.py); a "
        "hover loses less"
    )


def study_point(rate: float, seed: int, duration: float = 60.0) -> FloatArray:
    """Roll, pitch and yaw RMS error [deg] against the truth of the study's flight logged at
    ``rate`` [Hz] and replayed, after 5 s."""
    from helistate.config import EstimatorConfig
    from helistate.replay import replay
    from helistate.synthetic import synthetic_flight_log, synthetic_recording

    rec = synthetic_recording(seed, gyro_rate=400.0, duration=duration, trajectory="manoeuvring")
    log = synthetic_flight_log(rec, imu_rate=rate)
    # The gravity model in the cascade, whatever the flight looks like: the rate's cost alone.
    config = EstimatorConfig.replay()
    result = replay(log, config, settle=5.0, refuse_slow_imu=False)
    m = result.metrics["vs_truth"]["attitude_deg"]
    return np.array([m[a]["rms"] for a in ("roll", "pitch", "yaw")])
