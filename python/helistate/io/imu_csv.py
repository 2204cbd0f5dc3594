"""IMU recordings in CSV: named columns, units and sensor axes, with presets for the
layouts we have met (the sensorfusion MPU6050 set, x-io's Fusion sample data)."""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from helistate import _native
from helistate._arrays import FloatArray

_GYRO_SCALE = {"deg/s": math.pi / 180.0, "rad/s": 1.0}
_ACCEL_SCALE = {"g": _native.STANDARD_GRAVITY, "m/s2": 1.0}
_TIME_SCALE = {"s": 1.0, "ms": 1e-3, "us": 1e-6}
# FLU (x forward, y left, z up) to the body FRD frame: y and z change sign.
_FRAME_SIGN = {"frd": np.ones(3), "flu": np.array([1.0, -1.0, -1.0])}


@dataclass(frozen=True)
class CsvLayout:
    """Where a CSV keeps time, gyro and accelerometer, and in which units and axes.

    ``columns`` are header names in the order t, gyro x/y/z, accelerometer x/y/z;
    ``frame`` is the sensor's axes, ``"frd"`` (forward-right-down) or ``"flu"``
    (forward-left-up, as x-io's NWU convention and most breakout boards)."""

    columns: tuple[str, str, str, str, str, str, str]
    gyro_unit: str = "deg/s"
    accel_unit: str = "g"
    time_unit: str = "s"
    frame: str = "flu"

    def __post_init__(self) -> None:
        for field, value, allowed in (
            ("gyro_unit", self.gyro_unit, _GYRO_SCALE),
            ("accel_unit", self.accel_unit, _ACCEL_SCALE),
            ("time_unit", self.time_unit, _TIME_SCALE),
            ("frame", self.frame, _FRAME_SIGN),
        ):
            if value not in allowed:
                raise ValueError(f"{field}: {value!r} is not one of {sorted(allowed)}")
        if len(self.columns) != 7:
            raise ValueError(
                f"columns: need 7 names (t, gx, gy, gz, ax, ay, az), got {self.columns}"
            )


CSV_PRESETS: dict[str, CsvLayout] = {
    # sensorfusion MPU6050 static set (../shared/data/sensorfusion_mpu6050_static/SET2_README.md).
    "sensorfusion": CsvLayout(
        ("t_s", "gyro_x_dps", "gyro_y_dps", "gyro_z_dps", "acc_x_g", "acc_y_g", "acc_z_g")
    ),
    # x-io Technologies Fusion sample data: NWU sensor axes, deg/s and g (x-io Fusion README).
    "xio": CsvLayout(
        (
            "Time (s)",
            "Gyroscope X (deg/s)",
            "Gyroscope Y (deg/s)",
            "Gyroscope Z (deg/s)",
            "Accelerometer X (g)",
            "Accelerometer Y (g)",
            "Accelerometer Z (g)",
        )
    ),
}

#: Larger CSVs are refused rather than read into memory (an hour at 1 kHz is ~300 MB).
MAX_CSV_BYTES = 1 << 30


def _header(path: str | os.PathLike[str]) -> list[str]:
    with open(path, newline="", encoding="utf-8") as f:
        row = next(csv.reader(f), None)
    if row is None:
        raise ValueError(f"{path}: empty file, expected a header row")
    return [c.strip() for c in row]


def detect_layout(header: list[str]) -> str | None:
    """The name of the preset whose columns the header holds, if any."""
    for name, layout in CSV_PRESETS.items():
        if set(layout.columns) <= set(header):
            return name
    return None


def read_imu_csv(
    path: str | os.PathLike[str],
    preset: str | None = None,
    *,
    columns: tuple[str, ...] | None = None,
    gyro_unit: str | None = None,
    accel_unit: str | None = None,
    time_unit: str | None = None,
    frame: str | None = None,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Reads ``t`` [s], gyro [rad/s] and specific force [m/s²], both in body FRD, from a CSV
    with a header row. The layout is ``preset`` (default: the preset the header matches),
    with any of ``columns``, units and ``frame`` overriding it; without a match and without
    ``columns`` the error lists the header and the options."""
    p = Path(path)
    if not p.exists():
        raise ValueError(f"{path}: no such file")
    if not p.is_file():
        raise ValueError(f"{path}: not a regular file")
    if p.stat().st_size > MAX_CSV_BYTES:
        raise ValueError(f"{path}: {p.stat().st_size} bytes is above the {MAX_CSV_BYTES} limit")
    header = _header(p)
    if preset is not None and preset not in CSV_PRESETS:
        raise ValueError(f"preset: {preset!r} is not one of {sorted(CSV_PRESETS)}")
    name = preset or detect_layout(header)
    if name is None and columns is None:
        raise ValueError(
            f"{path}: columns {header} match no preset ({sorted(CSV_PRESETS)}); "
            "name them with --columns t,gx,gy,gz,ax,ay,az and give --gyro-unit, "
            "--accel-unit, --time-unit, --frame"
        )
    if name is None:
        unset = [
            k
            for k, v in (("gyro_unit", gyro_unit), ("accel_unit", accel_unit), ("frame", frame))
            if v is None
        ]
        if unset:
            raise ValueError(f"{path}: without a preset, give {', '.join(unset)} too")
        base = CsvLayout(("",) * 7)
    else:
        base = CSV_PRESETS[name]
    overrides = {
        k: v
        for k, v in {
            "gyro_unit": gyro_unit,
            "accel_unit": accel_unit,
            "time_unit": time_unit,
            "frame": frame,
        }.items()
        if v is not None
    }
    if columns is not None:
        overrides["columns"] = tuple(c.strip() for c in columns)  # type: ignore[assignment]
    layout = replace(base, **overrides)  # type: ignore[arg-type]
    missing = [c for c in layout.columns if c not in header]
    if missing:
        raise ValueError(f"{path}: missing columns {missing} (found {header})")
    index = [header.index(c) for c in layout.columns]
    try:
        data = np.loadtxt(p, delimiter=",", skiprows=1, usecols=index, ndmin=2, encoding="utf-8")
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None
    if len(data) < 2:
        raise ValueError(f"{path}: {len(data)} data row(s), need at least 2")
    bad = np.argwhere(~np.isfinite(data))
    if bad.size:
        row, col = (int(v) for v in bad[0])
        raise ValueError(f"{path}: row {row + 2}, column {layout.columns[col]!r} is not finite")
    sign = _FRAME_SIGN[layout.frame]
    t = data[:, 0] * _TIME_SCALE[layout.time_unit]
    gyro = data[:, 1:4] * _GYRO_SCALE[layout.gyro_unit] * sign
    accel = data[:, 4:7] * _ACCEL_SCALE[layout.accel_unit] * sign
    return t, gyro, accel
