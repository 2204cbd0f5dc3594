"""Barometric height from a log's static pressure.

The height comes from the pressure by the International Standard Atmosphere's troposphere
(U.S. Standard Atmosphere 1976; ICAO Doc 7488): ``h = T₀/L · (1 − (p/p₀)^(R L / g M))`` with
``T₀ = 288.15 K``, ``L = 0.0065 K/m``, ``p₀ = 101 325 Pa`` and exponent 0.190 263. Its zero
is the standard sea level, not the field's: the estimator learns the barometer's bias (its
zero, and the weather's and the sensor's drift) from GPS, so only height changes matter, and
those the formula gives to 0.2 % below 3 km whatever the day's sea-level pressure.
"""

from __future__ import annotations

import numpy as np

from helistate._arrays import FloatArray
from helistate.io.flightlog import Barometer

#: ISA sea-level pressure [Pa] and temperature [K], lapse rate [K/m], exponent R·L/(g·M).
SEA_LEVEL_PRESSURE = 101_325.0
SEA_LEVEL_TEMPERATURE = 288.15
LAPSE_RATE = 0.0065
EXPONENT = 0.190_263

#: Pressures a barometer in flight can read [Pa]: from 12 km up to below the Dead Sea.
PRESSURE_RANGE = (19_000.0, 110_000.0)


def pressure_height(pressure: FloatArray) -> FloatArray:
    """ISA height [m] of static pressure [Pa] (the module's formula)."""
    p = np.asarray(pressure, dtype=np.float64)
    ratio = p / SEA_LEVEL_PRESSURE
    return SEA_LEVEL_TEMPERATURE / LAPSE_RATE * (1.0 - np.power(ratio, EXPONENT))


def baro_height(baro: Barometer | None) -> tuple[FloatArray, FloatArray] | None:
    """``(t, height)`` of a log's barometer, the samples whose pressure is a pressure (finite,
    inside :data:`PRESSURE_RANGE`: a glitch or a unit mistake is dropped, not fused); ``None``
    without a barometer or without one usable sample."""
    if baro is None or len(baro.t) == 0:
        return None
    p = np.asarray(baro.pressure, dtype=np.float64)
    t = np.asarray(baro.t, dtype=np.float64)
    lo, hi = PRESSURE_RANGE
    ok = np.isfinite(p) & np.isfinite(t) & (p >= lo) & (p <= hi)
    if not ok.any():
        return None
    return t[ok], pressure_height(p[ok])
