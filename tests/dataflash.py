"""A minimal ArduPilot DataFlash writer, test-only: FMT self-description, then messages in the
documented binary layout (0xA3 0x95, type id, packed fields), enough to exercise the reader."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

_STRUCT = {
    "Q": "Q",
    "q": "q",
    "b": "b",
    "B": "B",
    "h": "h",
    "H": "H",
    "i": "i",
    "I": "I",
    "f": "f",
    "d": "d",
    "c": "h",
    "C": "H",
    "e": "i",
    "E": "I",
    "L": "i",
    "n": "4s",
    "N": "16s",
    "Z": "64s",
}


class Writer:
    def __init__(self) -> None:
        self.buf = bytearray()
        self.types: dict[str, tuple[int, str]] = {}
        self.define("FMT", "BBnNZ", "Type,Length,Name,Format,Columns", type_id=128)

    def define(self, name: str, fmt: str, columns: str, type_id: int | None = None) -> None:
        tid = type_id if type_id is not None else 129 + len(self.types)
        length = 3 + struct.calcsize("<" + "".join(_STRUCT[c] for c in fmt))
        self.types[name] = (tid, fmt)
        self.buf += (
            b"\xa3\x95"
            + bytes([128])
            + struct.pack("<BB4s16s64s", tid, length, name.encode(), fmt.encode(), columns.encode())
        )

    def write(self, name: str, *values: float) -> None:
        tid, fmt = self.types[name]
        scale = {"L": 1e7, "c": 100, "C": 100, "e": 100, "E": 100}
        packed = [
            round(v * scale[c]) if c in scale else v for c, v in zip(fmt, values, strict=True)
        ]
        self.buf += (
            b"\xa3\x95"
            + bytes([tid])
            + struct.pack("<" + "".join(_STRUCT[c] for c in fmt), *packed)
        )

    def save(self, path: Path) -> None:
        path.write_bytes(bytes(self.buf))


def write_synthetic(
    path: Path,
    rec: object,
    lat0: float = 47.4,
    lon0: float = 8.5,
    params: dict[str, float] | None = None,
    vibe: list[tuple[float, float, float, float, int]] | None = None,
    zero_mag: bool = False,
) -> None:
    """A DataFlash log of a synthetic recording: PARM (``params``), IMU, MAG (a field with
    dip; zeros with ``zero_mag``), GPS, ATT, and ``vibe`` rows (t [s], VibeX, VibeY, VibeZ,
    Clip) as VIBE of IMU 0 beside a VIBE of IMU 1 that the reader must skip."""
    from helistate import rotations

    w = Writer()
    w.define("PARM", "QNf", "TimeUS,Name,Value")
    for name, value in (params or {}).items():
        w.write("PARM", 0, name.encode(), value)
    w.define("IMU", "QBffffff", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
    w.define("MAG", "QBfff", "TimeUS,I,MagX,MagY,MagZ")
    w.define("GPS", "QBBIHBfLLf", "TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt")
    w.define("ATT", "Qfff", "TimeUS,Roll,Pitch,Yaw")
    w.define("VIBE", "QBfffI", "TimeUS,IMU,VibeX,VibeY,VibeZ,Clip")
    for t, x, y, z, clip in vibe or []:
        us = round(t * 1e6) + 1_000_000
        w.write("VIBE", us, 0, x, y, z, clip)
        w.write("VIBE", us, 1, 99.0, 99.0, 99.0, 12345)
    field_ned = np.array([0.21, 0.0, 0.43])  # gauss, declination 0
    q = rec.truth_quaternion  # type: ignore[attr-defined]
    euler = np.degrees(rotations.to_euler(q))
    for k, t in enumerate(rec.gyro_t):  # type: ignore[attr-defined]
        us = round(t * 1e6) + 1_000_000
        w.write("IMU", us, 0, *rec.gyro[k], *rec.accel[k])  # type: ignore[attr-defined]
        x, y, z, s = q[k]
        r = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - s * z), 2 * (x * z + s * y)],
                [2 * (x * y + s * z), 1 - 2 * (x * x + z * z), 2 * (y * z - s * x)],
                [2 * (x * z - s * y), 2 * (y * z + s * x), 1 - 2 * (x * x + y * y)],
            ]
        )
        w.write("MAG", us, 0, *(0.0 * field_ned if zero_mag else r.T @ field_ned))
        w.write("ATT", us, *euler[k])
    for j, t in enumerate(rec.gps_t):  # type: ignore[attr-defined]
        n, e, d = rec.gps[j]  # type: ignore[attr-defined]
        lat = lat0 + np.degrees(n / 6_371_000.0)
        lon = lon0 + np.degrees(e / (6_371_000.0 * np.cos(np.radians(lat0))))
        us = round(t * 1e6) + 1_000_000
        w.write("GPS", us, 0, 3, 200_000_000 + us // 1000, 2300, 12, 0.8, lat, lon, 400.0 - d)
    w.save(path)


def to_text(binary: Path, text: Path) -> None:
    """A binary DataFlash log in the text form Mission Planner writes (``.log``): its FMT
    lines, then one line per message of its (scaled) values."""
    from pymavlink import mavutil

    m = mavutil.mavlink_connection(str(binary))
    with text.open("w") as out:
        while (msg := m.recv_match()) is not None:
            if msg.get_type() == "FMT":
                out.write(
                    f"FMT, {msg.Type}, {msg.Length}, {msg.Name}, {msg.Format}, {msg.Columns}\n"
                )
                continue
            values = [getattr(msg, c) for c in msg.get_fieldnames()]
            out.write(
                ", ".join(
                    [msg.get_type(), *(repr(v) if isinstance(v, float) else str(v) for v in values)]
                )
                + "\n"
            )
    m.close()
