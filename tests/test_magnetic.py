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
        # EKF2: lookup and save → the parameter is PX4's own table at its last fix, used where
        # it agrees with the lookup at this fix; a saved 0 (a first flight) or another
        # place's value is not this fix's lookup: the model stands for PX4's table.
        ({"EKF2_DECL_TYPE": 7, "EKF2_MAG_DECL": 2.5}, "px4", ZURICH, 2.5, "own lookup"),
        ({"EKF2_DECL_TYPE": 7, "EKF2_MAG_DECL": 0.0}, "px4", ZURICH, model, "World Magnetic"),
        ({"EKF2_DECL_TYPE": 7, "EKF2_MAG_DECL": 12.0}, "px4", ZURICH, model, "World Magnetic"),
        # the lookup serves from the fix on; without a fix, the parameter.
        ({"EKF2_DECL_TYPE": 7, "EKF2_MAG_DECL": 2.5}, "px4", None, 2.5, "no fix"),
        # lookup without saving → the lookup, redone here.
        ({"EKF2_DECL_TYPE": 1, "EKF2_MAG_DECL": 2.5}, "px4", ZURICH, model, "World Magnetic"),
        # no lookup → the parameter.
        ({"EKF2_DECL_TYPE": 0, "EKF2_MAG_DECL": -4.0}, "px4", ZURICH, -4.0, "EKF2_MAG_DECL"),
        # the attitude estimator's automatic declination needs a fix; without one, the value.
        ({"ATT_MAG_DECL_A": 1, "ATT_MAG_DECL": 0.0}, "px4", ZURICH, model, "ATT_MAG_DECL_A"),
        ({"ATT_MAG_DECL_A": 1, "ATT_MAG_DECL": 1.5}, "px4", None, 1.5, "ATT_MAG_DECL"),
        # ArduPilot keeps radians; its automatic declination (the default) is its own lookup
        # at the first fix, which the logged COMPASS_DEC may predate.
        (
            {"COMPASS_DEC": 0.1, "COMPASS_AUTODEC": 0},
            "ardupilot",
            ZURICH,
            math.degrees(0.1),
            "COMPASS_DEC",
        ),
        ({"COMPASS_DEC": 0.0, "COMPASS_AUTODEC": 1}, "ardupilot", ZURICH, model, "COMPASS_AUTODEC"),
        ({"COMPASS_DEC": 0.1}, "ardupilot", ZURICH, model, "COMPASS_AUTODEC = 1"),
        (
            {"COMPASS_DEC": 0.1, "COMPASS_AUTODEC": 1},
            "ardupilot",
            None,
            math.degrees(0.1),
            "no fix",
        ),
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


def rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Body → NED rotation matrix of 3-2-1 Euler angles."""
    cr, sr, cp, sp, cy, sy = (
        math.cos(roll),
        math.sin(roll),
        math.cos(pitch),
        math.sin(pitch),
        math.cos(yaw),
        math.sin(yaw),
    )
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def tumbling_log(
    offset: np.ndarray, soft: np.ndarray, seed: int = 0
) -> tuple[FlightLog, np.ndarray, np.ndarray]:
    """A vehicle at the Zurich fix turned by hand through 300 attitudes (any roll and yaw,
    pitch within ±57°), still for 0.2 s at each, its magnetometer with hard iron ``offset`` and soft
    iron ``soft``; the field is the model's there (declination and inclination). Returns the
    log, the attitude per IMU sample and the window times."""
    rng = np.random.default_rng(seed)
    model = model_field(*ZURICH, decimal_year(UTC_2022))
    d, i = math.radians(model.declination_deg), math.radians(model.inclination_deg)
    field = 0.48 * np.array([math.cos(i) * math.cos(d), math.cos(i) * math.sin(d), math.sin(i)])
    rate, hold = 50.0, 10
    attitudes = np.column_stack(
        [rng.uniform(-3.1, 3.1, 300), rng.uniform(-1.0, 1.0, 300), rng.uniform(-3.1, 3.1, 300)]
    )
    euler = np.repeat(attitudes, hold, axis=0)
    t = np.arange(len(euler)) / rate
    r = [rotation(*e).T for e in euler]  # NED → body
    accel = np.array([m @ np.array([0.0, 0.0, -9.80665]) for m in r])
    mag = np.array([soft @ (m @ field) + offset for m in r])
    noise = rng.normal(0.0, 1e-4, mag.shape)
    base = log_with({})
    log = dataclasses.replace(
        base, imu_t=t, gyro=np.zeros_like(accel), accel=accel, mag_t=t, mag=mag + noise
    )
    return log, euler, t


def test_hard_iron_and_declination_are_both_recovered() -> None:
    from helistate.io.magcal import fit_calibration
    from helistate.io.pseudo import PseudoConfig, pseudo_measurements
    from helistate.rotations import wrap

    offset = np.array([0.12, -0.08, 0.05])  # gauss, a third of the field's 0.48
    soft = np.array([[1.08, 0.02, 0.0], [0.02, 0.95, -0.01], [0.0, -0.01, 1.0]])
    log, euler, t = tumbling_log(offset, soft)
    cal = fit_calibration(log.mag)
    assert cal.applied, cal.reason
    # The offset is added after the soft iron, so the ellipsoid's centre is the offset itself.
    assert np.linalg.norm(cal.offset - offset) < 0.05 * np.linalg.norm(offset)
    s = pseudo_measurements(log)
    ct, yaw = s.compass
    truth = np.interp(ct, t, np.unwrap(euler[:, 2]))
    err = np.degrees(wrap(yaw - truth))
    assert np.sqrt(np.mean(err**2)) < 0.5, np.sqrt(np.mean(err**2))
    # Uncalibrated, the same heading is off by degrees.
    raw = pseudo_measurements(log, PseudoConfig(calibrate_magnetometer=False)).compass[1]
    assert np.sqrt(np.mean(np.degrees(wrap(raw - truth)) ** 2)) > 5.0


def test_calibration_refuses_a_log_that_does_not_rotate() -> None:
    from helistate.io.magcal import fit_calibration

    log, _, _ = tumbling_log(np.array([0.12, -0.08, 0.05]), np.eye(3))
    still = log.mag[:10]
    cal = fit_calibration(np.repeat(still, 20, axis=0))
    assert not cal.applied and "not enough rotation" in cal.reason


def test_windows_whose_dip_leaves_the_models_are_dropped_and_counted() -> None:
    from helistate.io.pseudo import pseudo_measurements_reported

    model = model_field(*ZURICH, decimal_year(UTC_2022))
    inc = math.radians(model.inclination_deg)
    field = np.array([math.cos(inc), 0.0, math.sin(inc)]) * 0.48
    log = static_log_with_field(field, np.eye(3))  # 4 s at 50 Hz: 40 windows of 0.1 s
    mag = log.mag.copy()
    mag[50:60] += np.array([0.0, 0.0, -0.3])  # one window: a current nearby lifts the field
    _, windows = pseudo_measurements_reported(dataclasses.replace(log, mag=mag))
    assert windows["compass_windows_dropped"] == 2  # the disturbed samples span two windows
    _, clean = pseudo_measurements_reported(log)
    assert clean["compass_windows_dropped"] == 0


def test_in_a_coordinated_turn_the_dip_is_checked_against_the_attitude() -> None:
    # 45° of bank in a level turn: the accelerometer reads level (its specific force along
    # body z), so against it the Earth's field's dip swings by tens of degrees as the vehicle
    # turns and most compass windows are dropped as disturbed; against the attitude it is
    # the model's throughout.
    from helistate.io.pseudo import (
        PseudoConfig,
        pseudo_measurements_reported,
        specific_force_at_rest,
        tilt_at,
    )
    from helistate.rotations import from_euler

    model = model_field(*ZURICH, decimal_year(UTC_2022))
    inc = math.radians(model.inclination_deg)
    field = np.array([math.cos(inc), 0.0, math.sin(inc)]) * 0.48
    n = 200
    t = np.arange(n) / 50.0
    omega = 9.80665 / 20.0  # the yaw rate of a 45° turn at 20 m/s
    euler = np.column_stack([np.full(n, math.radians(45.0)), np.zeros(n), omega * t])
    q = from_euler(euler)
    body = [rotation(*e).T for e in euler]
    accel = np.tile([0.0, 0.0, -9.80665 * math.sqrt(2.0)], (n, 1))
    mag = np.array([b @ field for b in body])
    base = log_with({})
    log = dataclasses.replace(base, imu_t=t, gyro=np.zeros((n, 3)), accel=accel, mag_t=t, mag=mag)
    raw = field_check(log)
    assert float(raw["dip_spread_deg"]) > 10.0  # type: ignore[arg-type]
    up = specific_force_at_rest(tilt_at((t, q), t))
    checked = field_check(log, up)
    assert checked["dip_minus_model_deg"] == pytest.approx(0.0, abs=1e-6)
    assert checked["dip_spread_deg"] == pytest.approx(0.0, abs=1e-6)
    # The seed's rule takes no window of it for gravity, so no heading either.
    _, unaided = pseudo_measurements_reported(log)
    assert unaided["compass_windows"] == 0
    sensors, windows = pseudo_measurements_reported(
        log, PseudoConfig(declination_deg=0.0), attitude=(t, q)
    )
    assert windows["compass_windows_dropped"] == 0 and windows["compass_windows"] == 40
    # The heading from the attitude's tilt is the true one (the field's north is true north).
    yaw = sensors.compass[1]
    true_yaw = np.interp(sensors.compass[0], t, omega * t)
    assert np.allclose(np.angle(np.exp(1j * (yaw - true_yaw))), 0.0, atol=1e-3)


def test_a_corrupt_gps_date_falls_back_to_the_documented_year() -> None:
    # A flipped byte in a GPS week put a log in year 2794: the model's fallback year, said so.
    got = log_declination(log_with({}, utc=2.5e10))
    assert got.degrees == pytest.approx(model_field(*ZURICH, FALLBACK_YEAR).declination_deg)
    assert "outside the model's 2010–2030" in got.source, got.source
