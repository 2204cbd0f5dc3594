"""Magnetic declination of a log: what the autopilot that wrote it used, where its parameters
say, else the World Magnetic Model at the first GPS fix and the log's date.

A compass measures heading from magnetic north; the filters want it from true north, so
``ψ_true = ψ_magnetic + declination``. The World Magnetic Model is NOAA/BGS's (WMM2010 to
WMM2025 through ``pygeomag``, each valid for its five years).
"""

from __future__ import annotations

import datetime
import math
from dataclasses import dataclass

import numpy as np

from helistate._arrays import FloatArray
from helistate.io.flightlog import FlightLog

#: The date used for the magnetic model when a log has no UTC time (SITL logs, logs without a
#: GPS time): the WMM2025 epoch. The declination drifts by about 0.1–0.2° a year at mid
#: latitudes, so a log a few years off this date loses about that much.
FALLBACK_YEAR = 2025.0


@dataclass(frozen=True)
class MagneticField:
    """The model's field at a place and date: declination and inclination [deg], total
    intensity [nT]."""

    declination_deg: float
    inclination_deg: float
    intensity_nt: float


@dataclass(frozen=True)
class Declination:
    """A declination [deg] (east positive) and where it came from, in words."""

    degrees: float
    source: str


def decimal_year(utc: float) -> float:
    """UNIX seconds as a decimal year (2016-08-09 12:00 UTC → 2016.605)."""
    t = datetime.datetime.fromtimestamp(utc, tz=datetime.UTC)
    start = datetime.datetime(t.year, 1, 1, tzinfo=datetime.UTC)
    end = datetime.datetime(t.year + 1, 1, 1, tzinfo=datetime.UTC)
    return t.year + (t - start).total_seconds() / (end - start).total_seconds()


def model_field(latitude: float, longitude: float, altitude_m: float, year: float) -> MagneticField:
    """The World Magnetic Model's field at a geodetic latitude and longitude [deg], height
    above the ellipsoid [m] and decimal year (the model of that year's five-year span)."""
    from pygeomag import GeoMag

    if not (math.isfinite(latitude) and -90.0 <= latitude <= 90.0):
        raise ValueError(f"latitude: value {latitude} is out of range (allowed: -90 to 90 deg)")
    if not math.isfinite(longitude):
        raise ValueError(f"longitude: value {longitude} is not finite")
    if not (math.isfinite(year) and 2010.0 <= year < 2030.0):
        raise ValueError(
            f"year: value {year} is out of range (allowed: 2010 to 2030, the WMM2010–WMM2025 spans)"
        )
    r = GeoMag(base_year=int(year // 5 * 5)).calculate(
        glat=latitude, glon=longitude, alt=altitude_m * 1e-3, time=year
    )
    return MagneticField(float(r.d), float(r.i), float(r.f))


#: The years the World Magnetic Model covers (WMM2010 to WMM2025).
MODEL_YEARS = (2010.0, 2030.0)


def log_year(log: FlightLog) -> tuple[float, str]:
    """The decimal year for the magnetic model and why: the fix's UTC time, else (no UTC
    time, or one outside the model's years: a corrupt GPS week) :data:`FALLBACK_YEAR`."""
    if log.utc is None:
        return FALLBACK_YEAR, f"{FALLBACK_YEAR:.1f} (the log has no UTC time)"
    year = decimal_year(log.utc) if abs(log.utc) < 1e11 else math.inf
    if not (MODEL_YEARS[0] <= year < MODEL_YEARS[1]):
        return FALLBACK_YEAR, (
            f"{FALLBACK_YEAR:.1f} (the log's UTC time, year {year:.0f}, is outside the model's "
            f"{MODEL_YEARS[0]:.0f}–{MODEL_YEARS[1]:.0f})"
        )
    return year, f"{year:.2f} (the fix's UTC time)"


def _model_at_origin(log: FlightLog) -> Declination | None:
    if log.origin is None:
        return None
    lat, lon, alt = log.origin
    year, when = log_year(log)
    d = model_field(lat, lon, alt, year).declination_deg
    return Declination(d, f"World Magnetic Model at the first fix ({lat:.4f}°, {lon:.4f}°), {when}")


#: How far [deg] a saved PX4 lookup may sit from the World Magnetic Model at the log's fix and
#: still be PX4's table at that place: PX4's table is the model gridded at 10°, whose
#: interpolation error is a few tenths of a degree outside the polar regions (2.98° against
#: the model's 3.13° at the PX4 SITL home, 2022).
SAVED_LOOKUP_TOLERANCE_DEG = 1.0


def log_declination(log: FlightLog) -> Declination:
    """The declination the log's autopilot used, by its own parameters:

    * ArduPilot: with ``COMPASS_AUTODEC`` = 1 (its default) and a fix, its own lookup at the
      first fix — ArduPilot's table is a gridded World Magnetic Model, so the model at the
      fix and date stands for it (the logged ``COMPASS_DEC`` may predate the fix: 0 on
      logs whose parameters were written before it); else ``COMPASS_DEC`` [rad];
    * PX4 EKF2, ``EKF2_DECL_TYPE``: with bit 0 (geographic lookup) set and a fix, PX4's
      lookup at the fix, ``EKF2_MAG_DECL`` [deg] serving only until the fix. With bit 1
      (save) set too, the logged ``EKF2_MAG_DECL`` is PX4's own table at its last fix: where
      it is within :data:`SAVED_LOOKUP_TOLERANCE_DEG` of the model at this fix, it is that
      table here and is used; else (0 on a first flight, another place) the model stands for
      the table. With bit 0 clear, ``EKF2_MAG_DECL``;
    * PX4's attitude estimator: the lookup (the model at the first fix) when
      ``ATT_MAG_DECL_A`` is 1 and the log has a fix, else ``ATT_MAG_DECL`` [deg];

    else the World Magnetic Model at the first fix, else 0 (said so)."""
    p = log.parameters
    model = _model_at_origin(log)
    if log.firmware == "ardupilot" and ("COMPASS_DEC" in p or "COMPASS_AUTODEC" in p):
        auto = int(p.get("COMPASS_AUTODEC", 1))
        if auto == 1 and model is not None:
            return Declination(model.degrees, f"COMPASS_AUTODEC = 1 (lookup): {model.source}")
        if "COMPASS_DEC" in p:
            dec = math.degrees(p["COMPASS_DEC"])
            why = "" if auto != 1 else " (COMPASS_AUTODEC = 1 but the log has no fix)"
            return Declination(dec, f"COMPASS_DEC = {dec:.2f}° in the log{why}")
    if "EKF2_DECL_TYPE" in p:
        kind = int(p["EKF2_DECL_TYPE"])
        if kind & 1 and model is not None:
            saved = p.get("EKF2_MAG_DECL")
            if kind & 2 and saved is not None:
                if abs(saved - model.degrees) <= SAVED_LOOKUP_TOLERANCE_DEG:
                    return Declination(
                        saved,
                        f"EKF2_MAG_DECL = {saved:.2f}° in the log, PX4's own lookup saved "
                        f"(EKF2_DECL_TYPE = {kind}; the model at the fix: {model.degrees:.2f}°)",
                    )
            return Declination(model.degrees, f"EKF2_DECL_TYPE = {kind} (lookup): {model.source}")
        if "EKF2_MAG_DECL" in p:
            why = f"EKF2_DECL_TYPE = {kind}" + (", no fix for the lookup" if kind & 1 else "")
            return Declination(
                p["EKF2_MAG_DECL"], f"EKF2_MAG_DECL = {p['EKF2_MAG_DECL']:.2f}° in the log ({why})"
            )
    if "ATT_MAG_DECL_A" in p or "ATT_MAG_DECL" in p:
        if int(p.get("ATT_MAG_DECL_A", 0)) == 1 and model is not None:
            return Declination(model.degrees, f"ATT_MAG_DECL_A = 1 (lookup): {model.source}")
        if "ATT_MAG_DECL" in p:
            return Declination(
                p["ATT_MAG_DECL"], f"ATT_MAG_DECL = {p['ATT_MAG_DECL']:.2f}° in the log"
            )
    if model is not None:
        return model
    return Declination(0.0, "no declination in the log and no GPS fix: 0")


#: How far the magnetometer's dip may sit from the model's inclination [deg] before the log's
#: field check says it is not measuring the Earth's field alone: the model is good to about
#: 0.2° outside magnetic anomalies, and the dip measured against a static accelerometer to a
#: degree or two.
DIP_TOLERANCE_DEG = 5.0


def dip_deg(mag: FloatArray, specific_force: FloatArray) -> FloatArray:
    """Dip below the horizontal [deg] of field rows ``mag`` against the gravity direction of
    specific force rows ``specific_force`` (a vehicle not accelerating), any units."""
    down = -specific_force / np.linalg.norm(specific_force, axis=1, keepdims=True)
    m = mag / np.linalg.norm(mag, axis=1, keepdims=True)
    out: FloatArray = np.degrees(np.arcsin(np.clip(np.sum(m * down, axis=1), -1.0, 1.0)))
    return out


def field_check(log: FlightLog, up: FloatArray | None = None) -> dict[str, object]:
    """How the log's magnetometer field compares with the Earth's: its dip below the horizontal
    (the angle to the gravity direction of the accelerometer at each magnetometer sample,
    median and spread), against the model's inclination at the first fix where the log has
    one. A dip far from the model's, or one that wanders while the vehicle sits still, is a
    magnetometer that sees more than the Earth (motors, currents, iron) or is mounted other
    than the log says: headings from it are suspect, whichever estimator made them.

    ``up``: the way up at each magnetometer sample in body axes (rows, any length), from an
    estimated attitude; without it, the accelerometer's specific force, which a manoeuvre
    turns away from the vertical (a false alarm)."""
    if len(log.mag_t) < 2 or len(log.imu_t) < 2:
        return {"samples": len(log.mag_t)}
    if up is None:
        up = np.column_stack([np.interp(log.mag_t, log.imu_t, log.accel[:, i]) for i in range(3)])
    dip = dip_deg(log.mag, up)
    out: dict[str, object] = {
        "samples": len(dip),
        "dip_median_deg": float(np.median(dip)),
        "dip_spread_deg": float(np.percentile(dip, 84) - np.percentile(dip, 16)) / 2,
    }
    if log.origin is not None:
        model = model_field(*log.origin, log_year(log)[0])
        off = float(np.median(dip)) - model.inclination_deg
        out["model_inclination_deg"] = model.inclination_deg
        out["dip_minus_model_deg"] = off
        out["consistent_with_model"] = bool(abs(off) <= DIP_TOLERANCE_DEG)
    return out
