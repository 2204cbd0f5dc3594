"""Readers of real flight logs into :class:`FlightLog` (sensors plus the autopilot's own
estimate), and the pseudo-measurements that turn a real IMU + magnetometer into the seed's
inclinometers and compass."""

from helistate.io.flightlog import FlightLog, Reference
from helistate.io.geodesy import geodetic_to_ned
from helistate.io.pseudo import PseudoConfig, pseudo_measurements
from helistate.io.readers import LogError, read_dataflash, read_log, read_px4log, read_ulog

__all__ = [
    "FlightLog",
    "LogError",
    "PseudoConfig",
    "Reference",
    "geodetic_to_ned",
    "pseudo_measurements",
    "read_dataflash",
    "read_log",
    "read_px4log",
    "read_ulog",
]
