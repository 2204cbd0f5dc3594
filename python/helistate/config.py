"""Estimator configuration: every noise density, sensor noise, gate and initial uncertainty.

All values are SI (rad, s); degrees appear only in the constructors' arguments named ``*_deg``.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

from helistate import _native
from helistate._io import atomic_text, read_config_toml

Integrator = Literal["commutator", "exponential"]
VelocitySource = Literal["aiding", "prior"]
Structure = Literal["cascade", "coupled"]
Scalar = Literal["f64", "f32"]
InclinometerModel = Literal["gravity", "specific_force"]

_DEG = math.pi / 180.0

#: The paper's values, from the native core: the single source of every default below.
_PAPER: dict[str, Any] = _native.estimator_defaults()


@dataclass(frozen=True)
class EstimatorConfig:
    """Configuration of both filters. ``EstimatorConfig.paper()`` gives the paper's values.

    The schema is the core's (``helistate_core::navigator::schema``): its field docs give the
    units, it supplies every default here and validates every value; ``tests/test_config.py``
    checks that these fields are exactly its fields.

    Attitude filter:
        gyro_rate_noise_density: σr, rate white noise [rad/s/√Hz].
        gyro_rate_random_walk_density: σw, rate random walk [rad/s²/√Hz].
        inclinometer_sigma: roll and pitch reading noise [rad].
        compass_sigma: heading reading noise [rad].
        initial_bias: initial gyro-bias estimate [rad/s].
        initial_bias_sigma: its standard deviation [rad/s].
        integrator: "commutator" (paper eq. 9) or "exponential" (mean rate only).
        compass_reset_timeout: yaw is reset to the compass after this long of unbroken
            rejection [s] (0 never resets).
        inclinometer_reset_timeout: the same for roll and pitch and the inclinometers.

    Position filter:
        accel_noise_density: σa, accelerometer white noise [m/s²/√Hz].
        gps_sigma, gps_vertical_sigma: GPS position noise, horizontal and down [m].
        gps_velocity_sigma: GPS velocity noise [m/s].
        initial_velocity_source: "aiding" (a GPS velocity of the first fix's time, else the
            difference of the first two fixes) or "prior" (the two fields below; the paper's
            vehicle starts at rest).
        initial_velocity, initial_velocity_sigma: prior on NED velocity [m/s].
        gps_reset_timeout: position and velocity are reset to GPS after this long of unbroken
            rejection [s] (0 never resets).
        estimate_accel_bias: add a 3-axis accelerometer-bias state (9 states).
        accel_bias_random_walk_density: its random walk [m/s³/√Hz].
        initial_accel_bias_sigma: its initial standard deviation [m/s²].
        attitude_coupling_time: τ [s] of the Gauss–Markov model that carries the attitude
            filter's uncertainty into the position filter (9 states); 0 gives the paper's fully
            decoupled filters. Cannot be combined with ``estimate_accel_bias``.

    Delays and gaps (the paper's delays are all 0):
        gps_delay, gps_velocity_delay, compass_delay, inclinometer_delay: a sample stamped t
            describes the vehicle at t − delay [s]; the filters fuse it at that time and the
            output predictor carries the estimate to the newest IMU sample.
        max_imu_gap: an IMU interval longer than this [s] restarts the filters from aiding.
        late_tolerance: an aiding sample the fusion horizon has passed by at most this [s]
            (default 0.02, at most 0.1 as PX4 EKF2) is fused at the horizon and counted as
            ``late``; an older one is refused as ``too_old``. A real-time loop that hands a
            sample over after the IMU sample following it needs this; sorted logs never do.
        covariance_period: both covariances step over IMU intervals of at least ¾ of this
            [s] (default 0.01: every sample at 100 Hz, every other at 200 Hz; 0: every
            sample), as PX4 EKF2 runs its covariance at 100 Hz.

    Input limits (a sample beyond them is an error naming it, never a state run to NaN):
        max_gyro_rate: largest gyro reading per axis [rad/s] (default 70, ±4000 °/s).
        max_specific_force: largest accelerometer reading per axis [m/s²] (default ±32 g).
        clipped_accel_sigma: acceleration noise per sample [m/s²] of an axis the log flags as
            clipped (``SensorLog.accel_clipped``; default 0.5 g as PX4 EKF2; 0 ignores flags).
            A clipped axis's accelerometer bias (with ``estimate_accel_bias``) is not learnt
            from the GPS updates after it.

    Vibration:
        adaptive_accel_noise: measure the vibration jitter of the integrated accelerometer
            (high-passed at ``vibration_cutoff``, leaky-integrated to velocity and position,
            averaged over 2 s) and count it as an error of the estimate: in the output
            covariance and in the GPS innovations (docs/DESIGN.md §4); a clipped axis's noise
            then also grows with how far the vibration overshoots the range. Off by default
            (the paper's filters).
        adaptive_gyro_noise: the same for the gyro: the attitude jitter of its integrated
            vibration counts in the attitude covariance and the inclinometer and compass
            innovations. Off by default.
        vibration_cutoff: acceleration and rotation faster than this [Hz] count as vibration
            (default 2).

    Inclinometers:
        inclinometer_model: what the inclinometers sense. "gravity" (the paper's ideal sensor:
            roll and pitch themselves) or "specific_force" (a pendulum, fluid level or
            accelerometer: the tilt of the specific force, which in a turn or a climb-out is not
            the attitude's). With "specific_force" the filter predicts each reading from its
            attitude and the kinematic acceleration of velocity aiding (GPS velocity, else its
            own velocity at the GPS fixes), and the acceleration's uncertainty is measurement
            noise; without velocity aiding a reading is used only while the accelerometer's
            norm is within ``inclinometer_accel_gate`` of g, and is counted in
            ``health["uncompensated_tilt"]``. The coupled structure uses such readings only to
            align or while aiding is lost. :func:`helistate.replay` sets it: its
            pseudo-inclinometers are the accelerometer's.
        inclinometer_lag: first-order lag of a specific-force inclinometer [s] (0: none).
        inclinometer_accel_gate: that tolerance [m/s²] (default 0.5).

    Structure:
        structure: "cascade" (default: the paper's attitude filter, and a position filter
            behind it that takes the estimated attitude as given) or "coupled" (one 15-state
            error-state filter of attitude, velocity, position, gyro and accelerometer bias:
            GPS corrects the attitude and the accelerometer bias is estimated;
            ``estimate_accel_bias`` and ``attitude_coupling_time`` do not apply, and it does
            not measure vibration).

    Scalar:
        scalar: "f64" (default) or "f32": the floating-point type the filters compute in.
            "f32" is what a Cortex-M4F's single-precision FPU runs (scripts/embedded); here it
            shows what single precision does to an estimate (:func:`helistate.estimate`,
            :func:`helistate.replay`, :func:`helistate.simulate`, the streaming
            :class:`helistate.Navigator`). Inputs are rounded to f32 as they enter, outputs
            widened to f64 as they leave; time stamps stay f64.

    Barometer (docs/EQUATIONS.md B1–B5; both structures):
        baro_sigma: barometric height noise [m].
        baro_bias_random_walk: random walk of the barometer's bias [m/√s]; the bias is
            estimated beside the filter (PX4 EKF2's design), set by the first reading.
        baro_ground_effect_height: below this height above the start [m] the barometer is
            not used: rotor downwash makes it read low by an amount it cannot tell from its
            bias, and GPS holds the height (0: never).
        baro_reset_timeout: the bias resets to the estimated height after this long of
            unbroken rejection [s] (0 never resets).
        baro_delay: a reading stamped t describes the vehicle at t − baro_delay [s].

    Gates:
        gate_probability: probability inside every aiding sensor's χ² gate (1.0: no gate).
        inclinometer_gate, compass_gate, gps_gate, gps_velocity_gate, baro_gate: that sensor's
            own gate as a NIS threshold, as PX4 EKF2 gives each aiding source its own (0, the
            default: the ``gate_probability`` quantile for its degrees of freedom;
            ``math.inf``: no gate). Covariance matching in :func:`helistate.replay` sets
            them so that matched noise never tightens a gate.
    """

    gyro_rate_noise_density: float = _PAPER["gyro_rate_noise_density"]
    gyro_rate_random_walk_density: float = _PAPER["gyro_rate_random_walk_density"]
    inclinometer_sigma: float = _PAPER["inclinometer_sigma"]
    compass_sigma: float = _PAPER["compass_sigma"]
    gate_probability: float = _PAPER["gate_probability"]
    inclinometer_gate: float = _PAPER["inclinometer_gate"]
    compass_gate: float = _PAPER["compass_gate"]
    gps_gate: float = _PAPER["gps_gate"]
    gps_velocity_gate: float = _PAPER["gps_velocity_gate"]
    initial_bias: tuple[float, float, float] = tuple(_PAPER["initial_bias"])
    initial_bias_sigma: float = _PAPER["initial_bias_sigma"]
    integrator: Integrator = _PAPER["integrator"]
    compass_reset_timeout: float = _PAPER["compass_reset_timeout"]
    inclinometer_reset_timeout: float = _PAPER["inclinometer_reset_timeout"]
    accel_noise_density: float = _PAPER["accel_noise_density"]
    gps_sigma: float = _PAPER["gps_sigma"]
    gps_vertical_sigma: float = _PAPER["gps_vertical_sigma"]
    gps_velocity_sigma: float = _PAPER["gps_velocity_sigma"]
    initial_velocity_source: VelocitySource = _PAPER["initial_velocity_source"]
    initial_velocity: tuple[float, float, float] = tuple(_PAPER["initial_velocity"])
    initial_velocity_sigma: float = _PAPER["initial_velocity_sigma"]
    gps_reset_timeout: float = _PAPER["gps_reset_timeout"]
    estimate_accel_bias: bool = _PAPER["estimate_accel_bias"]
    accel_bias_random_walk_density: float = _PAPER["accel_bias_random_walk_density"]
    initial_accel_bias_sigma: float = _PAPER["initial_accel_bias_sigma"]
    attitude_coupling_time: float = _PAPER["attitude_coupling_time"]
    gps_delay: float = _PAPER["gps_delay"]
    gps_velocity_delay: float = _PAPER["gps_velocity_delay"]
    compass_delay: float = _PAPER["compass_delay"]
    inclinometer_delay: float = _PAPER["inclinometer_delay"]
    max_imu_gap: float = _PAPER["max_imu_gap"]
    late_tolerance: float = _PAPER["late_tolerance"]
    covariance_period: float = _PAPER["covariance_period"]
    max_gyro_rate: float = _PAPER["max_gyro_rate"]
    max_specific_force: float = _PAPER["max_specific_force"]
    clipped_accel_sigma: float = _PAPER["clipped_accel_sigma"]
    adaptive_accel_noise: bool = _PAPER["adaptive_accel_noise"]
    adaptive_gyro_noise: bool = _PAPER["adaptive_gyro_noise"]
    vibration_cutoff: float = _PAPER["vibration_cutoff"]
    inclinometer_model: InclinometerModel = _PAPER["inclinometer_model"]
    inclinometer_lag: float = _PAPER["inclinometer_lag"]
    inclinometer_accel_gate: float = _PAPER["inclinometer_accel_gate"]
    baro_sigma: float = _PAPER["baro_sigma"]
    baro_gate: float = _PAPER["baro_gate"]
    baro_bias_random_walk: float = _PAPER["baro_bias_random_walk"]
    baro_ground_effect_height: float = _PAPER["baro_ground_effect_height"]
    baro_reset_timeout: float = _PAPER["baro_reset_timeout"]
    baro_delay: float = _PAPER["baro_delay"]
    structure: Structure = _PAPER["structure"]
    scalar: Scalar = _PAPER["scalar"]

    def __post_init__(self) -> None:
        for name in ("initial_bias", "initial_velocity"):
            try:
                v = tuple(float(b) for b in getattr(self, name))
            except (TypeError, ValueError) as e:
                raise ValueError(f"{name}: expected 3 numbers, got {getattr(self, name)!r}") from e
            if len(v) != 3:
                raise ValueError(f"{name}: expected 3 values, got {len(v)}")
            object.__setattr__(self, name, v)
        _native.validate_config(self.to_dict())

    @classmethod
    def paper(cls) -> EstimatorConfig:
        """The paper's values: σr = 0.009 °/s/√Hz, σw = 0.005012 °/s²/√Hz (read as a
        density), compass and inclinometers σ = 0.01 rad, σa = 0.05 m/s²/√Hz, GPS σ = 0.07 m.
        Attitude coupling (τ = 10 s) is on: it is not in the paper, whose filters are fully
        decoupled (``attitude_coupling_time=0``), and makes the position covariance honest."""
        return cls()

    @classmethod
    def replay(cls) -> EstimatorConfig:
        """Values for real MEMS logs replayed with accelerometer/magnetometer pseudo-
        measurements: gyro σr = 0.003 rad/s/√Hz and σw = 1e-4 rad/s²/√Hz (vibration-inflated
        MEMS class), accelerometer σa = 0.5 m/s²/√Hz, accelerometer-derived roll/pitch
        σ = 0.03 rad, magnetometer heading σ = 0.1 rad (uncalibrated hard iron and
        declination), GPS σ = 0.5 m horizontal and 1 m vertical, initial gyro bias ± 3 °/s."""
        return cls(
            gyro_rate_noise_density=0.003,
            gyro_rate_random_walk_density=1e-4,
            inclinometer_sigma=0.03,
            compass_sigma=0.1,
            initial_bias_sigma=3.0 * _DEG,
            accel_noise_density=0.5,
            gps_sigma=0.5,
            gps_vertical_sigma=1.0,
            gps_velocity_sigma=0.2,
        )

    def to_dict(self) -> dict[str, Any]:
        """All fields as plain Python values: the document the native core reads."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> EstimatorConfig:
        """From a dict of field values (missing ones keep the paper's); unknown keys are an
        error that lists the allowed ones."""
        complete = _native.validate_config(d)
        values: dict[str, Any] = {
            k: tuple(v) if isinstance(v, list | tuple) else v for k, v in complete.items()
        }
        return cls(**values)

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> EstimatorConfig:
        """Reads the ``[estimator]`` table of a TOML file (or the whole file if it has none)."""
        doc = read_config_toml(path)
        table = doc.get("estimator", doc)
        if not isinstance(table, dict):
            raise ValueError(f"{path}: [estimator] must be a table")
        return cls.from_dict(table)

    def toml_text(self, comments: Sequence[str] = ()) -> str:
        """The ``[estimator]`` table that :meth:`to_toml` writes, as text."""
        lines = ["# helistate estimator configuration (SI units)"]
        lines += [f"# {line}" for c in comments for line in c.splitlines()]
        return "\n".join(lines) + "\n" + _native.estimator_to_toml(self.to_dict())

    def to_toml(self, path: str | os.PathLike[str], comments: Sequence[str] = ()) -> None:
        """Writes an ``[estimator]`` table that :meth:`from_toml` reads back exactly, after
        ``comments`` as ``#`` lines (a comment with line breaks becomes several)."""
        with atomic_text(path) as f:
            f.write(self.toml_text(comments))
