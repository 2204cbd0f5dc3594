"""Readers of real flight logs into :class:`FlightLog` (sensors plus the autopilot's own
estimate), and the pseudo-measurements that turn a real IMU + magnetometer into the paper's
inclinometers and compass. :func:`read_sensor_log` is the one entry from a log file to the
:class:`~helistate.SensorLog` that :func:`helistate.estimate` takes."""

from __future__ import annotations

import os

from helistate.io.flightlog import FlightLog, Instances, Reference
from helistate.io.geodesy import geodetic_to_ned
from helistate.io.pseudo import PseudoConfig, pseudo_measurements
from helistate.io.readers import LogError, read_dataflash, read_log, read_px4log, read_ulog
from helistate.sensorlog import SensorLog


def read_sensor_log(
    path: str | os.PathLike[str],
    pseudo: PseudoConfig | None = None,
    sensors: Instances | None = None,
) -> SensorLog:
    """Reads a flight log (.ulg, .px4log, .bin) and derives inclinometer and compass
    pseudo-measurements from its IMU and magnetometer (:mod:`helistate.io.pseudo`);
    ``sensors`` chooses the instances read (:func:`read_log`)."""
    return pseudo_measurements(read_log(path, sensors), pseudo)


__all__ = [
    "FlightLog",
    "Instances",
    "LogError",
    "PseudoConfig",
    "Reference",
    "geodetic_to_ned",
    "pseudo_measurements",
    "read_dataflash",
    "read_log",
    "read_px4log",
    "read_sensor_log",
    "read_ulog",
]
