"""The magnetic declination of a log (helistate.io.magnetic): the World Magnetic Model against
NOAA's published test values, and which declination each autopilot's parameters say it used."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from helistate.io import FlightLog
from helistate.io.magnetic import (
    FALLBACK_YEAR,
    decimal_year,
    field_check,
    log_declination,
    model_field,
)

# NOAA/NCEI, WMM2020 test values (WMM2020_TEST_VALUES.txt, as published with the model):
# date, height [km], latitude, longitude [deg] → declination, inclination [deg], F [nT].
WMM2020_TEST_VALUES = [
    (2020.0, 65, 43, 93, 0.71, 63.87, 55348.7),
    (2020.0, 51, -33, 109, -5.78, -67.64, 56957.9),
    (2020.0, 3, -50, -103, 28.10, -55.01, 38917.2),
    (2020.0, 28, 89, -121, -112.41, 88.46, 56102.7),
]


@pytest.mark.parametrize(("year", "km", "lat", "lon", "d", "i", "f"), WMM2020_TEST_VALUES)
def test_model_matches_noaa_test_values(
    year: float, km: float, lat: float, lon: float, d: float, i: float, f: float
) -> None:
    m = model_field(lat, lon, km * 1e3, year)
    # The published values are rounded to 0.01° and 0.1 nT.
    assert m.declination_deg == pytest.approx(d, abs=0.006)
    assert m.inclination_deg == pytest.approx(i, abs=0.006)
    assert m.intensity_nt == pytest.approx(f, abs=0.06)


def test_model_refuses_what_it_does_not_cover() -> None:
    with pytest.raises(ValueError, match="year: value 2009"):
        model_field(47.0, 8.0, 0.0, 2009.5)
    with pytest.raises(ValueError, match="latitude: value 91"):
        model_field(91.0, 8.0, 0.0, 2020.0)


def test_decimal_year() -> None:
    assert decimal_year(0.0) == 1970.0
    # 2016-08-09 12:00 UTC: day 221.5 of a leap year.
    assert decimal_year(1470744000.0) == pytest.approx(2016 + 221.5 / 366, abs=1e-9)


ZURICH = (47.3977, 8.5456, 488.0)
UTC_2022 = 1651221936.0  # 2022-04-29


def log_with(
    parameters: dict[str, float],
    firmware: str = "px4",
    origin: tuple[float, float, float] | None = ZURICH,
    utc: float | None = UTC_2022,
) -> FlightLog:
    empty, vectors = np.zeros(0), np.zeros((0, 3))
    return FlightLog(
        source="synthetic",
        imu_t=empty,
        gyro=vectors,
        accel=vectors,
        mag_t=empty,
        mag=vectors,
        gps_t=empty,
        gps=vectors,
        gps_velocity=None,
        autopilot=None,
        firmware=firmware,
        parameters=parameters,
        origin=origin,
        utc=utc,
    )


def test_each_autopilot_parameter_is_read_as_that_autopilot_uses_it() -> None:
    model = model_field(*ZURICH, decimal_year(UTC_2022)).declination_deg
    assert 2.5 < model < 3.5  # Zurich, 2022
    cases = [
        # EKF2: lookup and save → the parameter holds the autopilot's own lookup.
        ({"EKF2_DECL_TYPE": 7, "EKF2_MAG_DECL": 2.5}, "px4", ZURICH, 2.5, "own lookup"),
        # lookup without saving → the lookup, redone here.
        ({"EKF2_DECL_TYPE": 1, "EKF2_MAG_DECL": 2.5}, "px4", ZURICH, model, "World Magnetic"),
        # no lookup → the parameter.
        ({"EKF2_DECL_TYPE": 0, "EKF2_MAG_DECL": -4.0}, "px4", ZURICH, -4.0, "EKF2_MAG_DECL"),
        # the attitude estimator's automatic declination needs a fix; without one, the value.
        ({"ATT_MAG_DECL_A": 1, "ATT_MAG_DECL": 0.0}, "px4", ZURICH, model, "ATT_MAG_DECL_A"),
        ({"ATT_MAG_DECL_A": 1, "ATT_MAG_DECL": 1.5}, "px4", None, 1.5, "ATT_MAG_DECL"),
        # ArduPilot keeps radians.
        ({"COMPASS_DEC": 0.1}, "ardupilot", ZURICH, math.degrees(0.1), "COMPASS_DEC"),
        # nothing in the log: the model at the fix; nothing at all: 0, said so.
        ({}, "px4", ZURICH, model, "World Magnetic"),
        ({}, "px4", None, 0.0, "no declination"),
    ]
    for parameters, firmware, origin, want, source in cases:
        got = log_declination(log_with(parameters, firmware, origin))
        assert got.degrees == pytest.approx(want, abs=1e-9), (parameters, got)
        assert source in got.source, (parameters, got)


def test_a_log_without_utc_time_uses_the_documented_date() -> None:
    got = log_declination(log_with({}, utc=None))
    assert got.degrees == pytest.approx(model_field(*ZURICH, FALLBACK_YEAR).declination_deg)
    assert "no UTC time" in got.source


def static_log_with_field(field_ned: np.ndarray, body_from_ned: np.ndarray) -> FlightLog:
    """A vehicle sitting still with the given attitude (rows: body axes in NED), measuring
    gravity and ``field_ned`` in the body frame, at the Zurich fix."""
    n = 200
    t = np.arange(n) / 50.0
    accel = np.tile(body_from_ned @ np.array([0.0, 0.0, -9.80665]), (n, 1))
    mag = np.tile(body_from_ned @ field_ned, (n, 1))
    base = log_with({})
    return dataclasses.replace(base, imu_t=t, gyro=np.zeros((n, 3)), accel=accel, mag_t=t, mag=mag)


def test_field_check_compares_the_dip_with_the_model() -> None:
    model = model_field(*ZURICH, decimal_year(UTC_2022))
    inc = math.radians(model.inclination_deg)
    field = np.array([math.cos(inc), 0.0, math.sin(inc)]) * 0.48  # gauss, north and down
    c, s = math.cos(0.3), math.sin(0.3)
    tilted = np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])  # rolled 0.3 rad
    good = field_check(static_log_with_field(field, tilted))
    assert good["dip_minus_model_deg"] == pytest.approx(0.0, abs=1e-9)
    assert good["consistent_with_model"] is True
    # The magnetometer mounted with x and z swapped (what a wrong rotation parameter does).
    swap = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
    bad = static_log_with_field(field, tilted)
    bad = dataclasses.replace(bad, mag=bad.mag @ swap.T)
    check = field_check(bad)
    assert check["consistent_with_model"] is False
    assert abs(float(check["dip_minus_model_deg"])) > 20.0  # type: ignore[arg-type]
