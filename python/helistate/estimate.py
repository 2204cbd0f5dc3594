"""``estimate()``: both filters and dead reckoning over a whole ``SensorLog`` in one native call."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import NDArray

from helistate import _native, rotations
from helistate._arrays import FloatArray
from helistate.config import EstimatorConfig
from helistate.sensorlog import SensorLog

#: Status codes of aiding samples in batch outputs.
STATUS_REJECTED, STATUS_ACCEPTED, STATUS_SINGULAR, STATUS_NOT_INITIALISED = 0, 1, 2, 3
#: The sample reset the state to itself; it was older than the fusion horizon.
STATUS_RESET, STATUS_TOO_OLD = 4, 5
#: A specific-force inclinometer reading not used by design (uncompensated in accelerated
#: flight, or not needed by the coupled filter in aided flight).
STATUS_NOT_USED = 6


@dataclass(frozen=True)
class AidingResult:
    """Per-sample outcome of one aiding sensor, one row per sample of its stream.

    Attributes
    ----------
    t : (M,) array
        The samples' stamps [s].
    innovation : (M,) or (M, k) array
        Measurement minus prediction (radians for angles, metres or m/s for GPS); NaN where
        the sample was not fused.
    innovation_sigma : (M,) or (M, k) array
        1σ of the innovation predicted by the filter (same units).
    nis : (M,) array
        Normalised innovation squared, χ² with k degrees of freedom when consistent.
    status : (M,) uint8 array
        ``STATUS_*`` code of each sample; see the ``accepted``, ``rejected``, ``reset`` and
        ``too_old`` and ``not_used`` masks.
    """

    t: FloatArray
    innovation: FloatArray
    innovation_sigma: FloatArray
    nis: FloatArray
    status: NDArray[np.uint8]

    @property
    def accepted(self) -> NDArray[np.bool_]:
        """True where the sample corrected the state."""
        out: NDArray[np.bool_] = self.status == STATUS_ACCEPTED
        return out

    @property
    def rejected(self) -> NDArray[np.bool_]:
        """True where the χ² gate rejected the sample."""
        out: NDArray[np.bool_] = self.status == STATUS_REJECTED
        return out

    @property
    def reset(self) -> NDArray[np.bool_]:
        """True where the sample reset the state (after persistent rejection or a gap)."""
        out: NDArray[np.bool_] = self.status == STATUS_RESET
        return out

    @property
    def too_old(self) -> NDArray[np.bool_]:
        """True where the sample was older than the fusion horizon and not used."""
        out: NDArray[np.bool_] = self.status == STATUS_TOO_OLD
        return out

    @property
    def not_used(self) -> NDArray[np.bool_]:
        """True where a specific-force inclinometer reading was not used by design (the
        vehicle accelerating without velocity aiding to compensate it, or the coupled filter
        in aided flight)."""
        out: NDArray[np.bool_] = self.status == STATUS_NOT_USED
        return out


@dataclass(frozen=True)
class Resets:
    """Every reset of a run.

    Attributes
    ----------
    t : (R,) array
        Time of validity of each reset [s].
    kind : tuple of str
        Why: "gps_rejected", "compass_rejected", "inclinometer_rejected" (reset to the
        reading, or to its compensated tilt), "tilt_inflated" (uncompensated specific-force
        readings rejected: the tilt's covariance inflated, the attitude kept), "imu_gap",
        "following_attitude" or "baro_rejected" (the barometer's bias reset to the height).
    """

    t: FloatArray
    kind: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.kind)

    @classmethod
    def from_native(cls, d: dict[str, Any]) -> Resets:
        """From the native ``{"t", "kind"}`` dict."""
        return cls(np.asarray(d["t"], dtype=np.float64), tuple(d["kind"]))


#: The aiding sensors, in the native order, with their degrees of freedom.
AIDING_DOF: dict[str, int] = {
    "inclinometer": 2,
    "compass": 1,
    "gps": 3,
    "gps_velocity": 3,
    "baro": 1,
}


def run_native(
    sensors: SensorLog, config: EstimatorConfig, full_covariance: bool
) -> dict[str, Any]:
    """The raw native call: every stream of ``sensors`` in, a dict of arrays out."""
    s = sensors
    clipped = None
    if s.accel_clipped is not None:
        bits = s.accel_clipped.astype(np.uint8) << np.arange(3, dtype=np.uint8)
        clipped = np.ascontiguousarray(bits.sum(axis=1, dtype=np.uint8))
    r: dict[str, Any] = _native.run_navigation(
        *s.gyro,
        *s.accel,
        *s.inclinometer,
        *s.compass,
        *s.gps,
        *s.gps_velocity,
        config.to_dict(),
        full_covariance,
        clipped,
        *s.baro,
    )
    return r


def aiding_results(sensors: SensorLog, r: dict[str, Any]) -> dict[str, AidingResult]:
    """Per-stream aiding outcomes from a native result."""
    out = {}
    for name in AIDING_DOF:
        d = r[name]
        t = getattr(sensors, name)[0]
        out[name] = AidingResult(t, d["innovation"], d["innovation_sigma"], d["nis"], d["status"])
    return out


@dataclass(frozen=True)
class Estimate:
    """Result of :func:`estimate`: one row per gyro sample, from the first one at which both
    filters are initialised (attitude only if the log has no GPS).

    The states are the current-time output at each gyro sample. The covariances (and every
    ``*_sigma``) are the filters' at their fusion horizon, ``covariance_t``, which trails the
    row by the largest configured sensor delay (equal to ``t`` when every delay is 0).
    Covariance-derived fields are 1σ; the ``*_3sigma`` properties give the usual bounds.

    Attributes
    ----------
    t : (N,) array
        Time of each row [s]: the gyro samples' stamps.
    quaternion : (N, 4) array
        Attitude, body FRD → NED, scalar-last ``[x, y, z, w]`` with ``w >= 0``.
    gyro_bias : (N, 3) array
        Estimated gyro bias [rad/s], body axes.
    attitude_sigma : (N, 3) array
        1σ of the local attitude error δθ [rad], body axes (small angles: ≈ roll, pitch, yaw).
    gyro_bias_sigma : (N, 3) array
        1σ of the gyro-bias error [rad/s].
    dead_reckoning_quaternion : (N, 4) array
        Gyro integration alone from the filter's first attitude, for comparison.
    position, velocity : (N, 3) arrays or None
        NED position [m] about the first GPS fix and NED velocity [m/s]; ``None`` without GPS.
    position_sigma, velocity_sigma : (N, 3) arrays or None
        1σ of their errors per NED axis [m], [m/s].
    accel_bias : (N, 3) array or None
        Estimated accelerometer bias [m/s²] when ``estimate_accel_bias`` is on or the
        structure is "coupled".
    dead_reckoning_position, dead_reckoning_velocity : (N, 3) arrays or None
        Accelerometer integration alone from the filter's first state.
    inclinometer, compass, gps, gps_velocity, baro : AidingResult
        Per-sample outcome of each aiding stream (innovation, its σ, NIS, status).
    first_index : int
        Index of the first row in the input's gyro stream.
    covariance_t : (N,) array
        Time [s] the covariances of each row describe (the fusion horizon).
    resets : Resets
        Every reset, with its time and reason.
    counters : dict
        Per aiding sensor: accepted, rejected, skipped, resets, too_old, late (fused at
        the horizon, up to ``late_tolerance`` behind it; counted under its outcome too).
    health : dict
        The navigator's forced releases, lost events, resets and IMU gaps.
    attitude_covariance, position_covariance : arrays or None
        Full covariances per row when ``estimate(..., full_covariance=True)``.
    """

    t: FloatArray
    quaternion: FloatArray
    gyro_bias: FloatArray
    attitude_sigma: FloatArray
    gyro_bias_sigma: FloatArray
    dead_reckoning_quaternion: FloatArray
    position: FloatArray | None
    velocity: FloatArray | None
    position_sigma: FloatArray | None
    velocity_sigma: FloatArray | None
    accel_bias: FloatArray | None
    dead_reckoning_position: FloatArray | None
    dead_reckoning_velocity: FloatArray | None
    inclinometer: AidingResult
    compass: AidingResult
    gps: AidingResult
    gps_velocity: AidingResult
    baro: AidingResult
    first_index: int
    covariance_t: FloatArray
    resets: Resets
    counters: dict[str, dict[str, int]]
    health: dict[str, int]
    attitude_covariance: FloatArray | None = None
    position_covariance: FloatArray | None = None

    @cached_property
    def euler(self) -> FloatArray:
        """3-2-1 Euler angles ``[roll, pitch, yaw]`` [rad] of ``quaternion`` (computed on first
        use)."""
        return rotations.to_euler(self.quaternion)

    @cached_property
    def dead_reckoning_euler(self) -> FloatArray:
        """Euler angles of ``dead_reckoning_quaternion`` [rad]."""
        return rotations.to_euler(self.dead_reckoning_quaternion)

    @property
    def attitude_3sigma(self) -> FloatArray:
        """3σ bounds of the local attitude error [rad]."""
        return 3.0 * self.attitude_sigma

    @property
    def gyro_bias_3sigma(self) -> FloatArray:
        """3σ bounds of the gyro-bias error [rad/s]."""
        return 3.0 * self.gyro_bias_sigma

    @property
    def position_3sigma(self) -> FloatArray | None:
        """3σ bounds of the NED position error [m]."""
        return None if self.position_sigma is None else 3.0 * self.position_sigma

    @property
    def velocity_3sigma(self) -> FloatArray | None:
        """3σ bounds of the NED velocity error [m/s]."""
        return None if self.velocity_sigma is None else 3.0 * self.velocity_sigma

    @property
    def nis(self) -> dict[str, FloatArray]:
        """NIS of every aiding sensor, by name."""
        return {name: getattr(self, name).nis for name in AIDING_DOF}


def estimate(
    sensors: SensorLog, config: EstimatorConfig | None = None, *, full_covariance: bool = False
) -> Estimate:
    """Runs both filters and dead reckoning over ``sensors`` in one native call."""
    if not isinstance(sensors, SensorLog):
        raise TypeError(f"sensors: expected a SensorLog, got {type(sensors).__name__}")
    cfg = config or EstimatorConfig.paper()
    missing = [n for n in ("inclinometer", "compass") if len(getattr(sensors, n)[0]) == 0]
    if missing and len(sensors.gyro[0]):
        warnings.warn(
            f"sensors has no {' and no '.join(missing)} samples: the attitude filter starts "
            "from the first inclinometer and compass pair, so the estimate is empty",
            stacklevel=2,
        )
    r = run_native(sensors, cfg, full_covariance)
    aiding = aiding_results(sensors, r)
    first_row = r["position_first_row"]
    has_position = "position" in r and first_row is not None
    s = slice(first_row if has_position else 0, None)
    att_sigma = r["attitude_sigma"][s]

    def pos(key: str) -> FloatArray | None:
        return r[key][s] if has_position else None

    psig = pos("position_sigma")
    return Estimate(
        t=r["t"][s],
        quaternion=r["quaternion"][s],
        gyro_bias=r["gyro_bias"][s],
        attitude_sigma=att_sigma[:, :3],
        gyro_bias_sigma=att_sigma[:, 3:],
        dead_reckoning_quaternion=r["dead_reckoning_quaternion"][s],
        position=pos("position"),
        velocity=pos("velocity"),
        position_sigma=None if psig is None else psig[:, :3],
        velocity_sigma=None if psig is None else psig[:, 3:6],
        accel_bias=pos("accel_bias")
        if cfg.estimate_accel_bias or cfg.structure == "coupled"
        else None,
        dead_reckoning_position=pos("dead_reckoning_position"),
        dead_reckoning_velocity=pos("dead_reckoning_velocity"),
        inclinometer=aiding["inclinometer"],
        compass=aiding["compass"],
        gps=aiding["gps"],
        gps_velocity=aiding["gps_velocity"],
        baro=aiding["baro"],
        first_index=int(r["first_index"]) + (first_row if has_position else 0),
        covariance_t=r["covariance_t"][s],
        resets=Resets.from_native(r["resets"]),
        counters=r["counters"],
        health=r["health"],
        attitude_covariance=r["attitude_covariance"][s] if full_covariance else None,
        position_covariance=pos("position_covariance") if full_covariance else None,
    )
