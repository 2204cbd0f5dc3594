"""Magnetometer calibration from a log's own data: hard iron (an offset) and soft iron (a
symmetric matrix), by fitting an ellipsoid to the field samples, as autopilot calibrations do.

The field seen by a magnetometer fixed to the vehicle lies on an ellipsoid,
``(m − b)ᵀ M (m − b) = 1``; ``W = M^{1/2}`` maps it back to a sphere. The fit is the
algebraic least-squares quadric ``a x² + b y² + c z² + 2f yz + 2g xz + 2h xy + 2p x + 2q y +
2r z = 1`` (Li & Griffiths 2004 without their shape constraint), accepted only when:

* the samples point in enough directions: the smallest eigenvalue of the covariance of the
  raw unit field directions (1/3 for a whole sphere) is at least ``MIN_COVERAGE``; a vehicle
  that only yaws leaves one axis unconstrained;
* the quadric is an ellipsoid (``M`` positive definite);
* the calibrated magnitude varies less than ``MAX_RESIDUAL`` and at most half as much as the
  raw one (so an already calibrated magnetometer is left alone).

A field that varies in time (motors, currents) fits no ellipsoid; the check says so.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from helistate._arrays import FloatArray

#: Smallest eigenvalue of the covariance of the field directions for a fit (a full sphere of
#: directions gives 1/3, a flat disc 0).
MIN_COVERAGE = 0.03
#: Largest relative spread (standard deviation over mean) of the calibrated field magnitude.
MAX_RESIDUAL = 0.02
#: Fewest samples to fit.
MIN_SAMPLES = 100


@dataclass(frozen=True)
class MagCalibration:
    """A fitted calibration, what it is worth, and whether it is applied (and why not)."""

    offset: FloatArray  # hard iron, the log's units
    soft_iron: FloatArray  # 3×3, m_cal = soft_iron @ (m − offset), radius kept
    coverage: float
    raw_spread: float
    residual: float
    applied: bool
    reason: str

    def apply(self, mag: FloatArray) -> FloatArray:
        """Calibrated samples (rows), or the samples unchanged if not applied."""
        if not self.applied:
            return mag
        out: FloatArray = (mag - self.offset) @ self.soft_iron.T
        return out

    def summary(self) -> dict[str, object]:
        """JSON-ready fields for ``replay.json``."""
        return {
            "applied": self.applied,
            "reason": self.reason,
            "offset": self.offset.tolist(),
            "soft_iron": self.soft_iron.tolist(),
            "coverage": self.coverage,
            "raw_spread": self.raw_spread,
            "residual": self.residual,
        }


def _spread(v: FloatArray) -> float:
    n = np.linalg.norm(v, axis=1)
    return float(np.std(n) / np.mean(n))


def fit_calibration(mag: FloatArray) -> MagCalibration:
    """Fits hard and soft iron to magnetometer rows ``mag`` (any unit); see the module."""
    identity, zero = np.eye(3), np.zeros(3)
    raw_spread = _spread(mag) if len(mag) else float("nan")

    def refused(reason: str, coverage: float = float("nan")) -> MagCalibration:
        return MagCalibration(zero, identity, coverage, raw_spread, raw_spread, False, reason)

    if len(mag) < MIN_SAMPLES:
        return refused(f"{len(mag)} samples, fewer than {MIN_SAMPLES}")
    # How far the field turned in the body frame, i.e. how much the vehicle rotated: judged on
    # the raw directions (a fit's centre is only as good as this coverage).
    raw = mag / np.linalg.norm(mag, axis=1, keepdims=True)
    coverage = float(np.linalg.eigvalsh(np.cov(raw.T))[0])
    if coverage < MIN_COVERAGE:
        return refused(
            f"not enough rotation to fit: direction coverage {coverage:.3f} < {MIN_COVERAGE}",
            coverage,
        )
    # Fitted in units of the median field strength: the quadric's coefficients are then of
    # order 1 whatever the log's unit (gauss, milligauss, tesla), and so is the fit's
    # conditioning; the calibrated field does not depend on the unit.
    unit = float(np.median(np.linalg.norm(mag, axis=1)))
    x, y, z = (mag / unit).T
    design = np.column_stack(
        [x * x, y * y, z * z, 2 * y * z, 2 * x * z, 2 * x * y, 2 * x, 2 * y, 2 * z]
    )
    p, *_ = np.linalg.lstsq(design, np.ones(len(mag)), rcond=None)
    a = np.array([[p[0], p[5], p[4]], [p[5], p[1], p[3]], [p[4], p[3], p[2]]])
    try:
        centre = -np.linalg.solve(a, p[6:])
    except np.linalg.LinAlgError:
        return refused("the fitted quadric has no centre")
    scale = 1.0 + centre @ a @ centre
    centre = centre * unit
    a = a / unit**2
    eig, vec = np.linalg.eigh(a / scale)
    if scale <= 0 or np.any(eig <= 0):
        return refused(
            "the field is not an ellipsoid (it varies in time: motors, currents?)", coverage
        )
    radius = float(np.mean(np.linalg.norm(mag - centre, axis=1)))
    soft = vec @ np.diag(np.sqrt(eig)) @ vec.T * radius
    calibrated = (mag - centre) @ soft.T
    residual = _spread(calibrated)
    if residual > MAX_RESIDUAL or residual > 0.5 * raw_spread:
        return MagCalibration(
            centre,
            soft,
            coverage,
            raw_spread,
            residual,
            False,
            f"the fit leaves a magnitude spread of {residual:.1%} (raw {raw_spread:.1%}): "
            "not applied",
        )
    return MagCalibration(centre, soft, coverage, raw_spread, residual, True, "fitted and applied")
