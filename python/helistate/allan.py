"""Sensor characterisation: overlapping Allan deviation and the IEEE 952 noise terms.

For rate samples ``ω_k`` at interval ``τ₀`` with integrated angle ``θ_k``, the overlapping
Allan variance at ``τ = mτ₀`` is (IEEE Std 952-1997, Annex C; Riley, NIST SP 1065, eq. 14)
``σ²(τ) = Σ_k (θ_{k+2m} − 2θ_{k+m} + θ_k)² / (2τ² (N − 2m))``. A sum of independent noises
adds in variance; we fit ``σ²(τ) = N²/τ + (2 ln 2/π) B² + K² τ/3`` — angle/velocity random walk
``N`` (the filter's white-noise density σr or σa), bias instability ``B`` and rate/acceleration
random walk ``K`` (σw) — by non-negative weighted least squares on relative residuals, each τ
weighted by its number of independent clusters ``T/τ``.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from helistate._arrays import FloatArray
from helistate.config import EstimatorConfig

BIAS_INSTABILITY_FACTOR = 2.0 * math.log(2.0) / math.pi  # σ² of flicker noise, IEEE 952 C.1.3


#: A step this many times the mean interval is a gap (or a corrupt stamp), not jitter: the
#: bursty MPU6050 logger of ../shared/data reaches 50× (0.5 s at 99 Hz).
MAX_GAP_STEPS = 100.0


def resample_uniform(t: FloatArray, x: FloatArray) -> tuple[float, FloatArray]:
    """Samples on a uniform grid at the mean rate (linear interpolation), for records whose
    timestamps jitter; the mean, not the median, because jittery loggers stamp in bursts.
    Returns ``(rate_hz, samples)``."""
    if len(t) < 2:
        raise ValueError("t: need at least two samples")
    steps = np.diff(t)
    back = np.flatnonzero(~(steps > 0))
    if back.size:
        i = int(back[0]) + 1
        raise ValueError(
            f"t[{i}]: time {t[i]!r} does not follow t[{i - 1}] = {t[i - 1]!r}; "
            "timestamps must increase (shuffled or repeated rows?)"
        )
    # The mean, not the median: loggers that stamp in bursts have a median far below it.
    typical = float(t[-1] - t[0]) / (len(t) - 1)
    jump = np.flatnonzero(steps > MAX_GAP_STEPS * typical)
    if jump.size:
        i = int(jump[0]) + 1
        raise ValueError(
            f"t[{i}]: a gap of {steps[i - 1]:.6g} s after t[{i - 1}] = {t[i - 1]!r}, "
            f"{steps[i - 1] / typical:.0f}× the mean step {typical:.6g} s; an Allan record "
            "must be one uninterrupted span (pick one with --window START:END)"
        )
    dt = float(t[-1] - t[0]) / (len(t) - 1)
    grid = np.arange(t[0], t[-1], dt)
    out = np.column_stack([np.interp(grid, t, x[:, i]) for i in range(x.shape[1])])
    return 1.0 / dt, out


def overlapping_adev(
    x: FloatArray, rate: float, points_per_decade: int = 8
) -> tuple[FloatArray, FloatArray]:
    """Overlapping Allan deviation of rate samples ``x`` (1-D) at ``rate`` Hz, at cluster
    sizes log-spaced up to a quarter of the record. Returns ``(taus, adev)``."""
    n = len(x)
    if n < 16:
        raise ValueError(f"x: {n} samples are too few for an Allan deviation (need >= 16)")
    theta = np.concatenate([[0.0], np.cumsum(x)]) / rate
    m_max = n // 4
    ms = np.unique(
        np.logspace(0, math.log10(m_max), int(points_per_decade * math.log10(m_max)) + 1).astype(
            int
        )
    )
    taus, avar = [], []
    for m in ms:
        d = theta[2 * m :] - 2.0 * theta[m:-m] + theta[: -2 * m]
        tau = m / rate
        taus.append(tau)
        avar.append(float(np.mean(d * d)) / (2.0 * tau * tau))
    return np.array(taus), np.sqrt(np.array(avar))


@dataclass(frozen=True)
class NoiseFit:
    """Fitted noise terms of one axis, in SI units, with what the record can support."""

    white: float  # N: rad/s/√Hz (gyro) or m/s²/√Hz (accelerometer)
    bias_instability: float  # B: rad/s or m/s²
    random_walk: float  # K: rad/s²/√Hz or m/s³/√Hz
    identifiable: dict[str, bool]
    relative_uncertainty: dict[str, float]

    def model(self, taus: FloatArray) -> FloatArray:
        """The fitted Allan deviation at ``taus``."""
        var = (
            self.white**2 / taus
            + BIAS_INSTABILITY_FACTOR * self.bias_instability**2
            + self.random_walk**2 * taus / 3.0
        )
        out: FloatArray = np.sqrt(var)
        return out


def relative_uncertainty(taus: FloatArray, duration: float) -> FloatArray:
    """1σ relative uncertainty of an Allan deviation at ``taus`` from a record of
    ``duration``: ``1/√(2(T/τ − 1))`` for ``T/τ`` independent clusters (Lesage & Audoin
    1973), the error bars of the plot."""
    clusters = np.maximum(duration / taus, 1.0 + 1e-12)
    out: FloatArray = 1.0 / np.sqrt(2.0 * (clusters - 1.0))
    return out


def fit_noise(
    taus: FloatArray, adev: FloatArray, duration: float, min_tau: float = 0.0
) -> NoiseFit:
    """Non-negative weighted least squares of the three-term model (module docstring).

    Cluster times below ``min_tau`` are left out: the sensor's own anti-alias filter correlates
    neighbouring samples and flattens the curve there (the CLI uses ten sample intervals).
    Weights are capped at 1000 clusters so the shortest τ do not decide the fit alone.

    A term is identifiable when it carries at least half of the fitted variance at some τ that
    still has ten or more independent clusters (``T/τ >= 10``); its relative uncertainty is
    that of the Allan deviation there, ``1/√(2(T/τ − 1))`` (Lesage & Audoin 1973).
    """
    keep = taus >= min_tau
    if np.count_nonzero(keep) < 3:
        raise ValueError(f"fit_noise: fewer than 3 cluster times at or above {min_tau} s")
    taus, adev = taus[keep], adev[keep]
    avar = adev**2
    clusters = duration / taus
    w = np.sqrt(np.clip(clusters - 1.0, 1.0, 1000.0))
    basis = np.column_stack([1.0 / taus, np.full_like(taus, BIAS_INSTABILITY_FACTOR), taus / 3.0])
    a = basis * (w / avar)[:, None]
    b = w  # relative residual (model − data)/data, weighted
    best: tuple[float, FloatArray] | None = None
    for active in itertools.product([False, True], repeat=3):
        cols = [i for i in range(3) if active[i]]
        if not cols:
            continue
        coef, *_ = np.linalg.lstsq(a[:, cols], b, rcond=None)
        if np.any(coef < 0):
            continue
        full = np.zeros(3)
        full[cols] = coef
        res = float(np.sum((a @ full - b) ** 2))
        if best is None or res < best[0]:
            best = (res, full)
    if best is None:
        raise ValueError("fit_noise: no non-negative fit")
    n2, b2, k2 = best[1]
    parts = np.column_stack([basis[:, 0] * n2, basis[:, 1] * b2, basis[:, 2] * k2])
    total = parts.sum(axis=1)
    names = ("white", "bias_instability", "random_walk")
    identifiable, uncertainty = {}, {}
    for i, name in enumerate(names):
        ok = (parts[:, i] >= 0.5 * total) & (clusters >= 10.0) & (parts[:, i] > 0)
        identifiable[name] = bool(np.any(ok))
        uncertainty[name] = (
            float(np.min(relative_uncertainty(taus[ok], duration))) if np.any(ok) else math.inf
        )
    return NoiseFit(math.sqrt(n2), math.sqrt(b2), math.sqrt(k2), identifiable, uncertainty)


#: A record moves (is no Allan record) when a 1 s mean of its gyro departs this far from the
#: record's mean [rad/s], or its gravity direction this far from its mean direction [rad]:
#: far above any MEMS bias wander on a bench (the MPU6050 set: below 0.05°/s and 0.1°).
MOTION_RATE = math.radians(1.0)
MOTION_TILT = math.radians(2.0)


def motion_check(t: FloatArray, gyro: FloatArray, accel: FloatArray) -> str | None:
    """Why the record is not static (one sentence), or ``None``: an Allan deviation of a
    moving record measures the motion, not the sensor's noise."""
    edges = np.arange(t[0], t[-1] + 1.0, 1.0)
    which = np.digitize(t, edges)
    means_w = np.array([gyro[which == k].mean(axis=0) for k in np.unique(which)])
    means_f = np.array([accel[which == k].mean(axis=0) for k in np.unique(which)])
    rate = float(np.max(np.linalg.norm(means_w - gyro.mean(axis=0), axis=1)))
    g = accel.mean(axis=0)
    cosines = means_f @ g / (np.linalg.norm(means_f, axis=1) * np.linalg.norm(g))
    tilt = float(np.max(np.arccos(np.clip(cosines, -1.0, 1.0))))
    if rate > MOTION_RATE or tilt > MOTION_TILT:
        return (
            f"the record moves (1 s mean rates up to {math.degrees(rate):.1f}°/s from their "
            f"mean, gravity direction up to {math.degrees(tilt):.1f}° from its mean): the Allan "
            "deviation measures that motion, not the sensor's noise; choose a static window "
            "(--window START:END)"
        )
    return None


def select_window(
    t: FloatArray, gyro: FloatArray, accel: FloatArray, start: float, end: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The samples with ``start <= t − t[0] <= end`` (seconds since the record's start)."""
    rel = t - t[0]
    keep = (rel >= start) & (rel <= end)
    if np.count_nonzero(keep) < 16:
        raise ValueError(
            f"window: {start:g}:{end:g} s holds {np.count_nonzero(keep)} samples of a "
            f"{rel[-1]:.1f} s record (need >= 16)"
        )
    return t[keep], gyro[keep], accel[keep]


AXES = ("gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z")


@dataclass(frozen=True)
class Characterisation:
    """Allan analysis of a static IMU record: per axis the curve and its fit, the record's
    rate and length, and the estimator configuration it supports (``notes`` say, per noise
    term, whether it came from the fit or was kept from :meth:`EstimatorConfig.replay`)."""

    rate_hz: float
    duration_s: float
    curves: dict[str, tuple[FloatArray, FloatArray, NoiseFit]]
    config: EstimatorConfig
    notes: list[str]
    #: Cluster times below this were left out of the fits (the sensor's anti-alias filter).
    min_tau_s: float

    def axes_summary(self) -> dict[str, dict[str, object]]:
        """Per axis the fitted terms, what is identifiable and the relative uncertainties."""
        return {
            name: {
                "white_noise_density": fit.white,
                "bias_instability": fit.bias_instability,
                "random_walk_density": fit.random_walk,
                "identifiable": fit.identifiable,
                "relative_uncertainty": fit.relative_uncertainty,
            }
            for name, (_, _, fit) in self.curves.items()
        }


def characterise(
    t: FloatArray, gyro: FloatArray, accel: FloatArray, source: str = "the record"
) -> Characterisation:
    """Allan deviation and noise fit of every axis of a static record (resampled at its mean
    rate), and the estimator configuration they support: σr, σw from the gyro axes and σa
    from the accelerometer axes (means over the three axes), where every axis identifies the
    term; otherwise the :meth:`EstimatorConfig.replay` value stays."""
    rate, samples = resample_uniform(t, np.hstack([gyro, accel]))
    duration = len(samples) / rate
    curves = {}
    min_tau = 10.0 / rate
    for j, name in enumerate(AXES):
        taus, adev = overlapping_adev(samples[:, j], rate)
        curves[name] = (taus, adev, fit_noise(taus, adev, duration, min_tau=min_tau))
    notes, values = [], {}
    for key, group, term in [
        ("gyro_rate_noise_density", "gyro", "white"),
        ("gyro_rate_random_walk_density", "gyro", "random_walk"),
        ("accel_noise_density", "accel", "white"),
    ]:
        fits = [curves[f"{group}_{a}"][2] for a in "xyz"]
        v = float(np.mean([getattr(fit, term) for fit in fits]))
        if all(fit.identifiable[term] for fit in fits) and v > 0:
            values[key] = v
            notes.append(f"{key}: {v:.4g} from the Allan fit of {source}")
        else:
            notes.append(f"{key}: not identifiable from {duration:.0f} s; kept the default")
    config = EstimatorConfig.from_dict({**EstimatorConfig.replay().to_dict(), **values})
    return Characterisation(rate, duration, curves, config, notes, min_tau)
