"""Geodetic latitude/longitude/altitude to local NED about a reference point.

Flat-earth (tangent-plane) approximation with the WGS-84 radii of curvature at the reference
latitude: ``n = Δφ (R_M + h₀)``, ``e = Δλ (R_N + h₀) cos φ₀``, ``d = −Δh``, where
``R_M = a(1 − e²)/(1 − e² sin²φ₀)^{3/2}`` and ``R_N = a/(1 − e² sin²φ₀)^{1/2}`` (e.g. Titterton
& Weston, *Strapdown Inertial Navigation Technology*, §3.7). Over the few kilometres of a
flight log the error is below a centimetre per 100 m, far under GPS noise.
"""

from __future__ import annotations

import numpy as np

from helistate._arrays import FloatArray

WGS84_A = 6_378_137.0
WGS84_E2 = 6.694_379_990_14e-3


def geodetic_to_ned(
    lat_deg: FloatArray, lon_deg: FloatArray, alt_m: FloatArray, ref: tuple[float, float, float]
) -> FloatArray:
    """NED [m] of the points relative to ``ref = (lat_deg, lon_deg, alt_m)``."""
    lat0, lon0, h0 = ref
    phi0 = np.radians(lat0)
    s2 = np.sin(phi0) ** 2
    rm = WGS84_A * (1 - WGS84_E2) / (1 - WGS84_E2 * s2) ** 1.5
    rn = WGS84_A / np.sqrt(1 - WGS84_E2 * s2)
    dlat = np.radians(np.asarray(lat_deg, dtype=np.float64) - lat0)
    dlon = np.radians(np.asarray(lon_deg, dtype=np.float64) - lon0)
    n = dlat * (rm + h0)
    e = dlon * (rn + h0) * np.cos(phi0)
    d = -(np.asarray(alt_m, dtype=np.float64) - h0)
    out: FloatArray = np.column_stack([n, e, d])
    return out
