"""Replay of a real flight log through both filters, compared with the autopilot's own
estimate (and with ground truth where a simulator logged it)."""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from helistate import rotations
from helistate._arrays import FloatArray
from helistate._native import chi2_quantile
from helistate.config import EstimatorConfig
from helistate.estimate import AIDING_DOF, Estimate, estimate
from helistate.io.flightlog import FlightLog, Reference
from helistate.io.imu_rate import ImuRateError, check_imu_rate, logged_rate
from helistate.io.magcal import fit_calibration
from helistate.io.magnetic import Declination, field_check, log_declination
from helistate.io.notch import Notch, notched
from helistate.io.pseudo import (
    PseudoConfig,
    pseudo_measurements_reported,
    specific_force_at_rest,
    tilt_at,
)
from helistate.io.quiet import quiet_windows
from helistate.io.readers import LogError
from helistate.io.sanity import dead_magnetometer
from helistate.io.vibration import (
    VibrationMetrics,
    vibration_metrics,
    vibration_summary,
    vibration_warnings,
)
from helistate.sensorlog import SensorLog


def interpolate_quaternions(t_ref: FloatArray, q_ref: FloatArray, t: FloatArray) -> FloatArray:
    """Reference quaternions at times ``t``: normalised linear interpolation between the
    neighbouring samples (signs aligned first), exact enough at logging rates."""
    q = q_ref.copy()
    flip = np.concatenate([[False], np.sum(q[1:] * q[:-1], axis=1) < 0])
    q[np.cumsum(flip) % 2 == 1] *= -1.0
    out = np.column_stack([np.interp(t, t_ref, q[:, i]) for i in range(4)])
    result: FloatArray = out / np.linalg.norm(out, axis=1, keepdims=True)
    return result


def _stats(x: FloatArray) -> dict[str, float]:
    return {"rms": float(np.sqrt(np.mean(x * x))), "max": float(np.max(np.abs(x)))}


def attitude_difference(
    t: FloatArray, q: FloatArray, ref: Reference, since: float
) -> dict[str, dict[str, float]]:
    """Roll, pitch and yaw difference [deg] (ours minus reference), RMS and max, over the
    common time span from ``since`` on."""
    m = (t >= max(since, ref.attitude_t[0])) & (t <= ref.attitude_t[-1])
    if not np.any(m):
        raise ValueError("no common time span with the reference attitude")
    qr = interpolate_quaternions(ref.attitude_t, ref.quaternion, t[m])
    d = np.degrees(rotations.wrap(rotations.to_euler(q[m]) - rotations.to_euler(qr)))
    return {axis: _stats(d[:, i]) for i, axis in enumerate(("roll", "pitch", "yaw"))}


def inside_3_sigma(
    t: FloatArray, q: FloatArray, sigma: FloatArray, ref: Reference, since: float
) -> dict[str, float]:
    """The share of samples from ``since`` on at which the reference's attitude is inside our
    ±3σ, per axis of the local error (``sigma``: its standard deviations, rad) and for all
    three at once: what the filter's reported uncertainty is worth against the truth."""
    m = (t >= max(since, ref.attitude_t[0])) & (t <= ref.attitude_t[-1])
    if not np.any(m):
        raise ValueError("no common time span with the reference attitude")
    qr = interpolate_quaternions(ref.attitude_t, ref.quaternion, t[m])
    inside = np.abs(rotations.attitude_error(qr, q[m])) <= 3.0 * sigma[m]
    out = {axis: float(np.mean(inside[:, i])) for i, axis in enumerate(("x", "y", "z"))}
    out["all"] = float(np.mean(inside.all(axis=1)))
    return out


def aligned_reference_position(ref: Reference, t: FloatArray, p: FloatArray) -> FloatArray | None:
    """The reference's position at times ``t``, shifted to equal ``p`` at ``t[0]`` (the
    estimators choose their NED origins differently); ``None`` without a reference position."""
    if ref.position is None or ref.position_t is None:
        return None
    pr = np.column_stack([np.interp(t, ref.position_t, ref.position[:, i]) for i in range(3)])
    out: FloatArray = pr + (p[0] - pr[0])
    return out


def position_difference(
    t: FloatArray, p: FloatArray, ref: Reference, since: float
) -> dict[str, float] | None:
    """Horizontal and vertical position difference [m], RMS and max, after aligning the two
    origins at the first common sample (the estimators choose their NED origins differently)."""
    if ref.position is None or ref.position_t is None:
        return None
    m = (t >= max(since, ref.position_t[0])) & (t <= ref.position_t[-1])
    if not np.any(m):
        return None
    pr = np.column_stack([np.interp(t[m], ref.position_t, ref.position[:, i]) for i in range(3)])
    d = p[m] - pr
    d -= d[0]
    h = np.linalg.norm(d[:, :2], axis=1)
    return {
        "horizontal_rms_m": float(np.sqrt(np.mean(h * h))),
        "horizontal_max_m": float(h.max()),
        "vertical_rms_m": float(np.sqrt(np.mean(d[:, 2] ** 2))),
        "vertical_max_m": float(np.abs(d[:, 2]).max()),
    }


#: Fewer innovations than this say nothing about a sensor's noise: no warning, no matching.
MIN_NIS_SAMPLES = 10


def nis_statistics(est: Estimate) -> dict[str, dict[str, Any]]:
    """Per aiding sensor: samples, fraction accepted, fraction rejected, mean NIS and its dof."""
    out = {}
    for name, dof in AIDING_DOF.items():
        r = getattr(est, name)
        n = len(r.status)
        if n == 0:
            continue
        nis = r.nis[np.isfinite(r.nis)]
        out[name] = {
            "samples": n,
            # The samples the NIS is a mean of: fused or gated, not those the filter left
            # unused (the coupled filter's inclinometer in aided flight).
            "with_nis": len(nis),
            "accepted_fraction": float(np.mean(r.accepted)),
            "rejected_fraction": float(np.mean(r.rejected)),
            # None, not NaN, without innovations (a barometer in ground effect): JSON's null.
            "nis_mean": float(np.mean(nis)) if len(nis) else None,
            "dof": dof,
        }
    return out


#: Defaults of the autopilots when their log does not say: PX4's ``EKF2_GPS_DELAY`` (110 ms)
#: and ArduPilot's u-blox driver delay, used when ``GPS_DELAY_MS`` is 0 (120 ms; 220 ms for
#: older receivers).
PX4_DEFAULT_GPS_DELAY = 0.11
ARDUPILOT_DEFAULT_GPS_DELAY = 0.12


def log_gps_delay(log: FlightLog) -> tuple[float, str]:
    """The GPS delay [s] the autopilot that wrote ``log`` assumed, and where it came from: the
    log's own parameter (PX4 ``SENS_GPS0_DELAY`` or ``EKF2_GPS_DELAY`` [ms], LPE's
    ``LPE_GPS_DELAY`` [s]; ArduPilot ``GPS1_DELAY_MS`` or ``GPS_DELAY_MS`` [ms], 0 meaning
    its driver's default), else that firmware's default."""
    p = log.parameters
    if log.firmware == "ros":
        return 0.0, "a ROS NavSatFix is stamped with its fix's time (header.stamp): no delay"
    if log.firmware == "ardupilot":
        for name in ("GPS1_DELAY_MS", "GPS_DELAY_MS"):
            if name in p:
                if p[name] > 0:
                    return p[name] * 1e-3, f"{name} = {p[name]:g} ms in the log"
                return (
                    ARDUPILOT_DEFAULT_GPS_DELAY,
                    f"{name} = 0 in the log: ArduPilot's u-blox driver default, 120 ms",
                )
        return (
            ARDUPILOT_DEFAULT_GPS_DELAY,
            "no GPS delay parameter in the log: ArduPilot's u-blox driver default, 120 ms",
        )
    for name in ("SENS_GPS0_DELAY", "EKF2_GPS_DELAY"):
        if name in p:
            return p[name] * 1e-3, f"{name} = {p[name]:g} ms in the log"
    if "LPE_GPS_DELAY" in p:
        return p["LPE_GPS_DELAY"], f"LPE_GPS_DELAY = {p['LPE_GPS_DELAY']:g} s in the log"
    return PX4_DEFAULT_GPS_DELAY, "no GPS delay parameter in the log: PX4's default, 110 ms"


#: The barometer delays the autopilots assume when their log does not say: PX4's
#: ``EKF2_BARO_DELAY`` (0 ms) and ArduPilot's ``EK3_HGT_DELAY`` (60 ms).
PX4_DEFAULT_BARO_DELAY = 0.0
ARDUPILOT_DEFAULT_BARO_DELAY = 0.06


def _barometer_summary(
    log: FlightLog, est: Estimate, delay: float, source: str
) -> dict[str, Any] | None:
    """What the replay did with the log's barometer: its record, its readings, how many the
    filters fused and how many they left out near the ground, the delay it was fused at."""
    if log.baro is None:
        return None
    status = est.baro.status
    return {
        "source": log.baro.source,
        "readings": len(status),
        "fused": int(np.sum(status == 1)),
        "rejected": int(np.sum(status == 0)),
        "not_used_in_ground_effect": int(np.sum(status == 6)),
        "delay_s": delay,
        "delay_source": source,
    }


def log_baro_delay(log: FlightLog) -> tuple[float, str]:
    """The barometer delay [s] the autopilot that wrote ``log`` assumed, and where it came
    from: PX4's ``EKF2_BARO_DELAY``, ArduPilot's ``EK3_HGT_DELAY`` (``EK2_HGT_DELAY``) [ms],
    else that firmware's default; a ROS ``FluidPressure`` is stamped at its sample."""
    p = log.parameters
    if log.firmware == "ros":
        return 0.0, "a ROS FluidPressure is stamped with its sample's time: no delay"
    names, default, firmware = (
        (("EK3_HGT_DELAY", "EK2_HGT_DELAY"), ARDUPILOT_DEFAULT_BARO_DELAY, "ArduPilot's")
        if log.firmware == "ardupilot"
        else (("EKF2_BARO_DELAY",), PX4_DEFAULT_BARO_DELAY, "PX4's")
    )
    for name in names:
        if name in p:
            return p[name] * 1e-3, f"{name} = {p[name]:g} ms in the log"
    return (
        default,
        f"no barometer delay parameter in the log: {firmware} default, {default * 1e3:.0f} ms",
    )


@dataclass(frozen=True)
class ReplayResult:
    """What a replay produced and how it compares.

    Attributes
    ----------
    log : FlightLog
        The log as read (magnetometer calibrated where that fit was good).
    sensors : SensorLog
        What the filters were fed: IMU, GPS and the pseudo-inclinometers and compass.
    estimate : Estimate
        Both filters, from the first GPS fix (attitude only without GPS).
    attitude : Estimate
        The attitude filter alone over the whole log.
    config : EstimatorConfig
        The configuration the filters ran with (the log's GPS delay filled in).
    metrics : dict
        Everything ``replay.json`` holds: differences to the autopilot and truth, NIS,
        delays, heading, vibration, resets, counters, health, warnings.
    vibration : VibrationMetrics or None
        Vibration of the raw IMU over time (before any notch).
    """

    log: FlightLog
    sensors: SensorLog
    estimate: Estimate
    attitude: Estimate
    config: EstimatorConfig
    metrics: dict[str, Any] = field(default_factory=dict)
    vibration: VibrationMetrics | None = None

    def export(
        self, target: str | os.PathLike[str], fmt: str | None = None
    ) -> list[os.PathLike[str]]:
        """The replay's time series — estimate, aiding, resets, the autopilot's estimate and
        the truth — written to ``target`` (a folder of Parquet or CSV files, or a ``.mcap``
        file; :mod:`helistate.export`, columns in docs/EXPORT.md). Returns the files."""
        from helistate import __version__
        from helistate.export import export, tables

        data = tables(
            self.attitude, self.estimate, {"autopilot": self.log.autopilot, "truth": self.log.truth}
        )
        meta = {"helistate_version": __version__, "source": self.log.source}
        return list(export(data, target, fmt, meta))


#: An autopilot tilt this far [deg] from the gravity direction in a quiet window is worth a
#: warning (an accelerometer bias alone tilts gravity by 0.6° per 0.1 m/s²).
QUIET_TILT_WARNING = 1.0
#: Mean NIS this far from its degrees of freedom (either way) is worth a warning.
NIS_WARNING_FACTOR = 3.0


def replay_warnings(metrics: dict[str, Any], gps_fixes: int) -> list[str]:
    """What a user should know before trusting the replay: no GPS, aiding noise far off
    the innovations it produced (mean NIS vs its dof), a magnetometer whose dip is not the
    Earth's, an autopilot attitude off the gravity direction where the vehicle was still."""
    out = []
    for w in metrics.get("quiet_windows", []):
        off = w.get("autopilot_minus_gravity_deg")
        if off is not None and max(abs(x) for x in off) > QUIET_TILT_WARNING:
            ours = w.get("ours_minus_gravity_deg", [float("nan")] * 2)
            out.append(
                f"still from {w['from_s']:.1f} to {w['to_s']:.1f} s, the autopilot's roll, "
                f"pitch are {off[0]:+.2f}°, {off[1]:+.2f}° off the gravity direction (ours "
                f"{ours[0]:+.2f}°, {ours[1]:+.2f}°); where the vehicle is still, gravity is the "
                "reference"
            )
    if gps_fixes == 0:
        out.append("the log has no GPS fixes: position and velocity were not estimated")
    for name, s in metrics["nis"].items():
        mean, dof = s["nis_mean"], s["dof"]
        if s["with_nis"] < MIN_NIS_SAMPLES or not np.isfinite(mean):
            continue
        if mean * NIS_WARNING_FACTOR < dof:
            out.append(
                f"{name}: mean NIS {mean:.3g} for {dof} dof: the configured noise is "
                f"{dof / max(mean, 1e-12):.0f}× too cautious (in variance)"
            )
        elif mean > NIS_WARNING_FACTOR * dof:
            out.append(
                f"{name}: mean NIS {mean:.3g} for {dof} dof: the configured noise is "
                f"{mean / dof:.0f}× too optimistic (in variance), or the sensor is disturbed"
            )
    field = metrics["heading"]["field"]
    if field.get("dip_spread_deg", 0.0) > 3.0:
        out.append(
            f"the magnetometer's dip wanders by ±{field['dip_spread_deg']:.1f}° "
            "(the Earth's field's is fixed): headings from it are suspect"
        )
    if field.get("consistent_with_model") is False:
        out.append(
            f"the magnetometer's dip ({field['dip_median_deg']:.1f}°) is "
            f"{field['dip_minus_model_deg']:+.1f}° off the Earth's field here "
            f"({field['model_inclination_deg']:.1f}°): headings from it are suspect"
        )
    return out


#: Per filter: its process-noise densities, and its aiding sensors (of
#: :func:`nis_statistics`) with their noise settings, the first the one that sets λ.
MATCHED_FILTERS: dict[str, tuple[tuple[str, ...], dict[str, tuple[str, ...]]]] = {
    "attitude": (
        ("gyro_rate_noise_density", "gyro_rate_random_walk_density"),
        {"inclinometer": ("inclinometer_sigma",), "compass": ("compass_sigma",)},
    ),
    "position": (
        ("accel_noise_density", "accel_bias_random_walk_density"),
        {
            "gps": ("gps_sigma", "gps_vertical_sigma"),
            "gps_velocity": ("gps_velocity_sigma",),
            "baro": ("baro_sigma",),
        },
    ),
}
#: Per aiding sensor: its own gate field and its degrees of freedom.
SENSOR_GATES: dict[str, tuple[str, int]] = {
    "inclinometer": ("inclinometer_gate", 2),
    "compass": ("compass_gate", 1),
    "gps": ("gps_gate", 3),
    "gps_velocity": ("gps_velocity_gate", 3),
    "baro": ("baro_gate", 1),
}
#: Covariance matching stops once every mean NIS is within this factor of its dof.
MATCHED = 1.25
#: At most this many runs, and variances change by at most this factor per run.
MATCHING_RUNS = 10
MAX_STEP = 100.0


#: The per-row attitude fields of an :class:`Estimate`.
_ATTITUDE_ROWS = (
    "t",
    "quaternion",
    "gyro_bias",
    "attitude_sigma",
    "gyro_bias_sigma",
    "dead_reckoning_quaternion",
    "covariance_t",
)


def attitude_over_log(attitude_only: Estimate, full: Estimate, cfg: EstimatorConfig) -> Estimate:
    """The attitude over the whole log: the attitude-only run, which the cascade's attitude
    filter with the paper's inclinometer model gives whatever GPS does. The coupled filter's
    attitude sees GPS from the first fix on, and so does the cascade's with
    ``inclinometer_model = "specific_force"`` (the velocity aiding compensates its
    inclinometers); each is the attitude-only run's until then: its rows from the first fix
    come from ``full``."""
    sees_gps = cfg.structure == "coupled" or cfg.inclinometer_model == "specific_force"
    if not sees_gps or full.position is None or len(full.t) == 0:
        return attitude_only
    head = attitude_only.t < full.t[0]
    rows: dict[str, Any] = {
        f: np.concatenate([getattr(attitude_only, f)[head], getattr(full, f)])
        for f in _ATTITUDE_ROWS
    }
    return dataclasses.replace(attitude_only, **rows)


def matched_noise(
    cfg: EstimatorConfig,
    nis: dict[str, dict[str, Any]],
    damping: dict[str, float] | None = None,
) -> tuple[EstimatorConfig, dict[str, float]]:
    """One step of innovation-based covariance matching (Mehra 1970; Mohamed & Schwarz 1999,
    *J. Geodesy* 73) that keeps the estimate where it can: per filter, its process noise and
    all its aiding noise are scaled by one factor λ, the mean NIS / dof of its first sensor
    (the inclinometers for the attitude filter, GPS position for the position filter).
    Scaling Q and R together scales P and S alike and leaves the gains, and so the estimate
    of that channel (tilt; position), as they were but for the initial covariance's
    transient, while its NIS comes to its dof. Each other sensor then has its σ scaled to
    its own factor (heading; GPS velocity). A sensor's step is taken to the power
    ``damping[sensor]`` (default 1: the whole step), at most ``MAX_STEP``. Returns the
    configuration and each sensor's mean NIS / dof it was computed from (sensors with fewer
    than ``MIN_NIS_SAMPLES`` innovations are left out; a filter whose first sensor is left out
    takes λ from the next)."""
    changes: dict[str, Any] = {}
    factors: dict[str, float] = {}
    for process, sensors in MATCHED_FILTERS.values():
        own = {
            n: float(np.clip(nis[n]["nis_mean"] / nis[n]["dof"], 1 / MAX_STEP, MAX_STEP))
            for n in sensors
            if n in nis
            and nis[n]["with_nis"] >= MIN_NIS_SAMPLES
            and np.isfinite(nis[n]["nis_mean"])
        }
        if not own:
            continue
        factors.update({n: nis[n]["nis_mean"] / nis[n]["dof"] for n in own})
        power = {n: (damping or {}).get(n, 1.0) for n in own}
        first = next(iter(own))
        lam = own[first] ** power[first]
        for f in process:
            changes[f] = getattr(cfg, f) * float(np.sqrt(lam))
        for n, factor in own.items():
            for f in sensors[n]:
                changes[f] = getattr(cfg, f) * float(np.sqrt(factor ** power[n]))
    return dataclasses.replace(cfg, **changes), factors


def kept_gates(configured: EstimatorConfig, matched: EstimatorConfig) -> EstimatorConfig:
    """``matched`` with each sensor's gate kept where the ``configured`` noise put it, in
    innovation units: a sensor whose variance was scaled by λ has its NIS threshold divided
    by λ. Matching then changes the uncertainty the filters report, not which samples they
    trust; with the tilt channel's Q and R scaled together (:func:`matched_noise`) the tilt
    is the configured run's but for the initial transient. A mean taken over a whole log
    says little of its worst seconds: with the gate probability kept instead, a tightened
    gate refused 18 inclinometer windows of a hand-held turn on ``sample.ulg`` (the tilt
    difference to the autopilot doubled) and made GPS reject fixes and diverge on
    ``sample_px4_events`` before its NIS reached its dof; a widened one let more vibrating
    windows in on ``sess005`` (roll 4 % further from the autopilot)."""
    changes: dict[str, Any] = {}
    for _, sensors in MATCHED_FILTERS.values():
        for name, fields in sensors.items():
            gate = SENSOR_GATES[name][0]
            lam = (getattr(matched, fields[0]) / getattr(configured, fields[0])) ** 2
            if lam == 1.0:
                continue
            changes[gate] = effective_gate(configured, name) / lam
    return dataclasses.replace(matched, **changes)


def effective_gate(cfg: EstimatorConfig, sensor: str) -> float:
    """The NIS threshold ``sensor``'s gate applies under ``cfg``: its own, else the
    ``gate_probability`` quantile for its degrees of freedom (``inf``: no gate)."""
    gate, dof = SENSOR_GATES[sensor]
    own: float = getattr(cfg, gate)
    p = cfg.gate_probability
    return own if own > 0 else (math.inf if p >= 1 else chi2_quantile(p, dof))


def _matched(factors: dict[str, float]) -> bool:
    """Whether every sensor's mean NIS is within ``MATCHED`` of its dof."""
    return all(1 / MATCHED <= f <= MATCHED for f in factors.values())


#: The share of a log's half-second windows whose mean specific-force magnitude departs from g
#: by more than the pseudo-inclinometer's gate, above which a log with GPS is accelerated
#: flight and the replay's default is the compensated coupled filter. The magnitude of each
#: sample, averaged: a rotation leaves it unchanged and noise averages out (the vector's mean
#: over a window shrinks as the vehicle turns, and a slow log's noise alone leaves the gate).
#: Measured on the shared logs: those that fly 17–31 % (dronekit 17.0 %, skapila 17.5 %,
#: px4tools 31.2 %; there the compensated coupled filter is 16–69 % closer in tilt), those
#: that sit, hover or hop 0–6.3 % (there it costs up to 0.7°); a synthetic manoeuvre logged
#: at 16 Hz with 400 Hz noise, 12.4 %: docs/ACCELERATED_FLIGHT.md. A sustained longitudinal
#: acceleration hardly changes the magnitude (1.6 m/s² adds 0.13 m/s²): such a flight keeps
#: the gravity model unless configured.
ACCELERATED_SHARE = 0.15
#: The windows of that test [s].
ACCELERATED_WINDOW = 0.5


def accelerated_share(log: FlightLog, gate: float) -> float:
    """The share of :data:`ACCELERATED_WINDOW` windows whose mean specific-force magnitude
    is more than ``gate`` [m/s²] from g."""
    from helistate.io.pseudo import G, _window_means

    if len(log.imu_t) < 2:
        return 0.0
    magnitude = np.linalg.norm(log.accel, axis=1)[:, None]
    _, _, mean = _window_means(log.imu_t, magnitude, float(log.imu_t[0]), 1 / ACCELERATED_WINDOW)
    return float(np.mean(np.abs(mean[:, 0] - G) > gate))


def default_config(
    log: FlightLog, pseudo: PseudoConfig | None = None
) -> tuple[EstimatorConfig, dict[str, Any]]:
    """The replay's configuration when none is given, and why: ``EstimatorConfig.replay()``
    with the gravity model in the cascade, or — where the log has GPS and is accelerated flight
    (:data:`ACCELERATED_SHARE`) — with ``inclinometer_model = "specific_force"`` in the coupled
    structure, which takes the accelerometer for the specific force it is."""
    gate = (pseudo or PseudoConfig()).accel_gate
    share = accelerated_share(log, gate)
    base = EstimatorConfig.replay()
    chosen = {"accelerated_share": share, "threshold": ACCELERATED_SHARE}
    if len(log.gps_t) and share > ACCELERATED_SHARE:
        cfg = dataclasses.replace(base, inclinometer_model="specific_force", structure="coupled")
        why = (
            f"accelerated flight ({share:.0%} of the {ACCELERATED_WINDOW:g} s windows' specific "
            f"force more than {gate:g} m/s² from g) with GPS: the specific-force model, coupled"
        )
    else:
        cfg = base
        reason = "no GPS to compensate with" if not len(log.gps_t) else "not accelerated flight"
        why = f"{reason} ({share:.0%} of the windows off g): the gravity model, cascade"
    return cfg, {**chosen, "chosen": why}


def replay(
    log: FlightLog,
    config: EstimatorConfig | None = None,
    pseudo: PseudoConfig | None = None,
    settle: float = 2.0,
    gps_delay: float | None = None,
    notch: Notch | None = None,
    adapt_noise: bool = False,
    refuse_slow_imu: bool = True,
    baro_delay: float | None = None,
) -> ReplayResult:
    """Runs :func:`helistate.estimate` on the log's sensors (inclinometer and compass derived
    by :func:`pseudo_measurements`) and compares with the autopilot's estimate after
    ``settle`` seconds, and with ground truth if the log has it.

    GPS position and velocity are fused at their time of validity: ``gps_delay`` [s] if
    given, else the delay the log's autopilot assumed (:func:`log_gps_delay`); the barometer
    likewise (``baro_delay``, :func:`log_baro_delay`); headings are
    true with the declination of ``pseudo`` if given, else the one the autopilot used
    (:func:`helistate.io.magnetic.log_declination`), from the magnetometer calibrated against
    the log's own data where that fit is good (:func:`helistate.io.magcal.fit_calibration`).
    The metrics say which were used (``delays``, ``heading``: declination, calibration and
    the field check, with the compass windows dropped), what the IMU went through
    (``vibration``: :func:`helistate.io.vibration.vibration_summary` of the raw IMU, with the
    inclinometer windows its clipping cost), and what the filters did beyond fusing
    (``resets``, ``counters``, ``health``). The log's clip flags reach the filter
    (``SensorLog.accel_clipped``). With ``notch``, gyro and accelerometer are notched first
    (:func:`helistate.io.notch.notched`). With ``adapt_noise``, the filters' noise is matched
    to their innovations (:func:`matched_noise`, repeated until every mean NIS is within
    ``MATCHED`` of its dof, at most ``MATCHING_RUNS`` runs, each sensor's gate kept in
    innovation units by :func:`kept_gates`); ``adapted_noise`` in the metrics gives the
    settings before and after (gates as NIS thresholds). An IMU logged too slowly is refused
    (:func:`helistate.io.imu_rate.check_imu_rate`) unless ``refuse_slow_imu`` is false (the
    rate study itself replays such logs), and warned about below 50 Hz. Without ``config``,
    :func:`default_config` chooses by the flight (``configuration`` in the metrics)."""
    if config is None:
        cfg, chosen = default_config(log, pseudo)
    else:
        cfg, chosen = config, {"chosen": "given"}
    try:
        rate_warning = check_imu_rate(log.imu_t, log.imu_integrated, log.source)
    except ImuRateError as e:
        if refuse_slow_imu:
            raise
        rate_warning = str(e)
    dead = dead_magnetometer(log)
    if dead is not None:
        raise LogError(
            f"{log.source}: {dead}: no heading to start the attitude filter from"
            + _other_instances(log, "mag")
        )
    if gps_delay is None:
        delay, source = log_gps_delay(log)
    else:
        delay, source = float(gps_delay), "given (--gps-delay)"
    if baro_delay is None:
        baro_delay, baro_source = log_baro_delay(log)
    else:
        baro_delay, baro_source = float(baro_delay), "given"
    cfg = dataclasses.replace(cfg, gps_delay=delay, gps_velocity_delay=delay, baro_delay=baro_delay)
    pseudo = pseudo or PseudoConfig()
    if cfg.inclinometer_model == "specific_force":
        pseudo = dataclasses.replace(pseudo, all_windows=True)
    shaking = vibration_metrics(log.imu_t, log.accel, log.gyro) if len(log.imu_t) > 1 else None
    if notch is not None:
        log = notched(log, notch)
    calibration = fit_calibration(log.mag) if pseudo.calibrate_magnetometer else None
    if calibration is not None and calibration.applied:
        log = dataclasses.replace(log, mag=calibration.apply(log.mag))
    pseudo = dataclasses.replace(pseudo, calibrate_magnetometer=False)
    if pseudo.declination_deg is None:
        declination = log_declination(log)
        pseudo = dataclasses.replace(pseudo, declination_deg=declination.degrees)
    else:
        declination = Declination(pseudo.declination_deg, "given (--declination)")
    sensors, windows = pseudo_measurements_reported(log, pseudo)
    clipped_windows = windows.pop("inclinometer_windows_clipped")
    if len(sensors.inclinometer[0]) == 0 or len(sensors.compass[0]) == 0:
        raise ValueError(
            f"{log.source}: no usable inclinometer/compass pseudo-measurements "
            "(the specific force never came within accel_gate of g)"
        )
    attitude_only = SensorLog(
        gyro=sensors.gyro, inclinometer=sensors.inclinometer, compass=sensors.compass
    )
    est = estimate(sensors, cfg)
    # Attitude over the whole log: the attitude filter never sees GPS, so running it without
    # the position streams gives the same attitude, from its own (earlier) start.
    att = attitude_over_log(estimate(attitude_only, cfg), est, cfg)
    # A second pass: the compass's tilt compensation and dip check from the estimated
    # attitude, not from the accelerometer, which in a manoeuvre is not the vertical.
    first_pass = (att.t, att.quaternion)
    sensors, windows = pseudo_measurements_reported(log, pseudo, attitude=first_pass)
    windows.pop("inclinometer_windows_clipped")
    attitude_only = SensorLog(
        gyro=sensors.gyro, inclinometer=sensors.inclinometer, compass=sensors.compass
    )
    est = estimate(sensors, cfg)
    att = attitude_over_log(estimate(attitude_only, cfg), est, cfg)
    adapted: dict[str, Any] | None = None
    if adapt_noise:
        configured = cfg

        def settings(c: EstimatorConfig) -> dict[str, float]:
            noise = {
                f: getattr(c, f)
                for process, sensors in MATCHED_FILTERS.values()
                for f in (*process, *(g for fields in sensors.values() for g in fields))
            }
            gates = {gate: effective_gate(c, name) for name, (gate, _) in SENSOR_GATES.items()}
            return noise | gates

        passes = 1
        damping: dict[str, float] = {}
        side: dict[str, float] = {}
        while passes < MATCHING_RUNS:
            nis = nis_statistics(est if est.position is not None else att)
            # The NIS of a sensor whose error is not white (a GPS or accelerometer bias) is
            # not proportional to its σ: a sensor whose step overshot has its next halved,
            # as a bisection.
            for name, x in nis.items():
                if x["with_nis"] < MIN_NIS_SAMPLES:
                    continue
                now = float(np.log(max(x["nis_mean"], 1e-300) / x["dof"]))
                if side.get(name, 0.0) * now < 0:
                    damping[name] = 0.5 * damping.get(name, 1.0)
                side[name] = now
            candidate, factors = matched_noise(cfg, nis, damping)
            if _matched(factors):
                break
            cfg = kept_gates(configured, candidate)
            est = estimate(sensors, cfg)
            att = attitude_over_log(estimate(attitude_only, cfg), est, cfg)
            passes += 1
        before, after = settings(configured), settings(cfg)
        adapted = {
            "runs": passes,
            "settings": {
                f: {"configured": v, "matched": after[f]}
                for f, v in before.items()
                if after[f] != v
            },
        }
    since = float(att.t[0]) + settle
    metrics: dict[str, Any] = {
        "source": log.source,
        "duration_s": log.duration,
        "settle_s": settle,
        "imu_samples": len(log.imu_t),
        "nis": nis_statistics(est if est.position is not None else att),
        "has_position": est.position is not None,
        "delays": {"gps_s": delay, "gps_source": source},
        "barometer": _barometer_summary(log, est, baro_delay, baro_source),
        "configuration": chosen,
        "adapted_noise": adapted,
        "heading": {
            "declination_deg": declination.degrees,
            "declination_source": declination.source,
            "field": {
                **field_check(log, specific_force_at_rest(tilt_at(first_pass, log.mag_t))),
                **windows,
            },
            "tilt_source": "the estimated attitude (a first pass)",
            "calibration": None if calibration is None else calibration.summary(),
        },
        "vibration": None
        if shaking is None
        else {
            **vibration_summary(log, shaking),
            "inclinometer_windows_clipped": clipped_windows,
            "notch_hz": None if notch is None else [*notch.sampled(_imu_rate(log))],
        },
        "resets": [
            {"t": float(t), "kind": k} for t, k in zip(est.resets.t, est.resets.kind, strict=True)
        ],
        "counters": est.counters,
        "health": est.health,
    }
    if shaking is not None:
        metrics["quiet_windows"] = quiet_windows(log, shaking, att.t, att.quaternion, log.autopilot)
    metrics["imu"] = {
        "rate_hz": logged_rate(log.imu_t),
        "integrated": log.imu_integrated,
        "sensors": dict(log.sensors),
    }
    metrics["references"] = {
        who: ref.name for who, ref in (("autopilot", log.autopilot), ("truth", log.truth)) if ref
    }
    metrics["warnings"] = [
        *log.warnings,
        *([rate_warning] if rate_warning else []),
        *replay_warnings(metrics, len(log.gps_t)),
    ]
    if metrics["vibration"] is not None:
        metrics["warnings"] += vibration_warnings(metrics["vibration"])
    for name, ref in (("autopilot", log.autopilot), ("truth", log.truth)):
        if ref is None:
            continue
        if len(ref.attitude_t) == 0:
            metrics["warnings"].append(
                f"the {name}'s attitude ({ref.name or 'as logged'}) has no usable sample: "
                "not compared"
            )
            continue
        block: dict[str, Any] = {
            "attitude_deg": attitude_difference(att.t, att.quaternion, ref, since)
        }
        if name == "truth":
            block["attitude_inside_3sigma"] = inside_3_sigma(
                att.t, att.quaternion, att.attitude_sigma, ref, since
            )
        if est.position is not None:
            # Position from the first fix on, after at most half its span (GPS may come late).
            span = float(est.t[-1] - est.t[0])
            block["position"] = position_difference(
                est.t, est.position, ref, float(est.t[0]) + min(settle, 0.5 * span)
            )
        metrics[f"vs_{name}"] = block
    if log.truth is not None and log.autopilot is not None and len(log.autopilot.attitude_t):
        # The autopilot scored against the same truth, on its own time base.
        a = log.autopilot
        metrics["autopilot_vs_truth"] = {
            "attitude_deg": attitude_difference(a.attitude_t, a.quaternion, log.truth, since)
        }
        if a.position is not None and a.position_t is not None:
            t0 = float(est.t[0]) if est.position is not None else since
            span = float(est.t[-1] - est.t[0]) if est.position is not None else 0.0
            metrics["autopilot_vs_truth"]["position"] = position_difference(
                a.position_t, a.position, log.truth, t0 + min(settle, 0.5 * span)
            )
    return ReplayResult(log, sensors, est, att, cfg, metrics, shaking)


def _other_instances(log: FlightLog, kind: str) -> str:
    """Advice to choose another sensor instance, where the reader could choose one."""
    return f"; choose another with --{kind} N" if kind in log.sensors else ""


def _imu_rate(log: FlightLog) -> float:
    return 1.0 / float(np.median(np.diff(log.imu_t)))
