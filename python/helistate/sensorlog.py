"""``SensorLog``: timestamped sensor streams, validated on construction, with a CSV form.

Every stream is ``(t, values)``: ``t`` of shape ``(n,)`` in seconds, non-decreasing, finite;
``values`` finite, of shape ``(n, 3)`` for gyro [rad/s], accel [m/s², body specific force],
gps [m, NED] and gps_velocity [m/s, NED], ``(n, 2)`` for inclinometer (roll, pitch) [rad] and
``(n,)`` for compass (yaw) [rad] and baro (height above the barometer's own zero, whose
offset need not be known) [m]. Frames and units as docs/DESIGN.md §3. ``accel_clipped``,
optional, flags per accelerometer sample the body axes that clipped at the sensor's range,
shape ``(n, 3)`` bool (the filter then inflates that axis's noise,
``EstimatorConfig.clipped_accel_sigma``); the CSV form does not hold it.

CSV layout (one sample per row, any order of rows; written sorted by stream then time)::

    # helistate SensorLog v1; SI units; NED and body FRD frames
    stream,t,v0,v1,v2
    gyro,0.01,0.001,-0.002,0.0003
    inclinometer,0.1,0.05,-0.02,
    compass,0.1,1.57,,

``stream`` is one of gyro, accel, inclinometer, compass, gps, gps_velocity, baro; ``v0..v2`` hold
the values (unused columns empty). Numbers are written with 17 significant digits, so a
round trip is exact.
"""

from __future__ import annotations

import csv
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from helistate._arrays import FloatArray
from helistate._io import atomic_text

#: Stream name → number of value columns (0 means a 1-D array).
STREAM_COLUMNS: dict[str, int] = {
    "gyro": 3,
    "accel": 3,
    "inclinometer": 2,
    "compass": 0,
    "gps": 3,
    "gps_velocity": 3,
    "baro": 0,
}

_HEADER = "# helistate SensorLog v1; SI units; NED and body FRD frames"

Stream = tuple[FloatArray, FloatArray]


#: Allowed ranges [rad] of angle streams, per column: values outside are a unit mistake
#: (degrees passed as radians) or garbage, never a real reading.
ANGLE_RANGES: dict[str, tuple[tuple[str, float], ...]] = {
    "inclinometer": (("roll", math.pi), ("pitch", math.pi / 2)),
    "compass": (("heading", 2 * math.pi),),
}


def _check_angles(name: str, v: FloatArray) -> None:
    cols = v.reshape(len(v), len(ANGLE_RANGES[name]))
    for j, (what, limit) in enumerate(ANGLE_RANGES[name]):
        bad = np.flatnonzero(np.abs(cols[:, j]) > limit * (1 + 1e-12))
        if bad.size:
            i = int(bad[0])
            raise ValueError(
                f"{name}[{i}]: {what} {cols[i, j]:g} rad is outside [-{limit:.4g}, {limit:.4g}] "
                "(angles are in radians)"
            )


def _clip_flags(flags: Any, n: int) -> NDArray[np.bool_] | None:
    if flags is None:
        return None
    a = np.asarray(flags)
    if a.shape != (n, 3):
        raise ValueError(f"accel_clipped: expected shape ({n}, 3) like accel, got {a.shape}")
    if a.dtype != np.bool_:
        raise ValueError(f"accel_clipped: expected booleans, got {a.dtype}")
    out: NDArray[np.bool_] = np.ascontiguousarray(a)
    return out


def _empty(name: str) -> Stream:
    cols = STREAM_COLUMNS[name]
    return np.zeros(0), np.zeros((0, cols)) if cols else np.zeros(0)


def _check(name: str, stream: Any) -> Stream:
    try:
        t_raw, v_raw = stream
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a (t, values) pair") from None
    try:
        t = np.ascontiguousarray(t_raw, dtype=np.float64)
        v = np.ascontiguousarray(v_raw, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name}: cannot be read as float64 numbers ({e})") from None
    cols = STREAM_COLUMNS[name]
    if t.ndim != 1:
        raise ValueError(f"{name}_t: expected shape (n,), got {t.shape}")
    want = (len(t), cols) if cols else (len(t),)
    if v.shape != want:
        shape = f"(n, {cols})" if cols else "(n,)"
        raise ValueError(f"{name}: expected shape {shape} with n = {len(t)}, got {v.shape}")
    bad_t = np.flatnonzero(~np.isfinite(t))
    if bad_t.size:
        i = int(bad_t[0])
        raise ValueError(f"{name}_t[{i}]: value {t[i]} is not finite")
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        i = int(back[0]) + 1
        raise ValueError(
            f"{name}_t[{i}]: time {t[i]} is before the previous time {t[i - 1]}; "
            "timestamps must be non-decreasing"
        )
    finite = np.isfinite(v) if v.ndim == 1 else np.isfinite(v).all(axis=1)
    bad_v = np.flatnonzero(~finite)
    if bad_v.size:
        i = int(bad_v[0])
        raise ValueError(f"{name}[{i}]: value {v[i]} is not finite")
    if name in ANGLE_RANGES:
        _check_angles(name, v)
    return t, v


@dataclass(frozen=True, init=False)
class SensorLog:
    """Timestamped sensor streams of one recording; any stream may be absent (empty)."""

    gyro: Stream
    accel: Stream
    inclinometer: Stream
    compass: Stream
    gps: Stream
    gps_velocity: Stream
    baro: Stream
    accel_clipped: NDArray[np.bool_] | None

    def __init__(
        self,
        gyro: Any = None,
        accel: Any = None,
        inclinometer: Any = None,
        compass: Any = None,
        gps: Any = None,
        gps_velocity: Any = None,
        accel_clipped: Any = None,
        baro: Any = None,
    ) -> None:
        given = {
            "gyro": gyro,
            "accel": accel,
            "inclinometer": inclinometer,
            "compass": compass,
            "gps": gps,
            "gps_velocity": gps_velocity,
            "baro": baro,
        }
        for name, stream in given.items():
            object.__setattr__(self, name, _empty(name) if stream is None else _check(name, stream))
        object.__setattr__(self, "accel_clipped", _clip_flags(accel_clipped, len(self.accel[0])))

    def streams(self) -> Iterator[tuple[str, Stream]]:
        """``(name, (t, values))`` for every stream, empty ones included."""
        for name in STREAM_COLUMNS:
            yield name, getattr(self, name)

    def __len__(self) -> int:
        return sum(len(t) for _, (t, _) in self.streams())

    def __repr__(self) -> str:
        parts = [f"{n}={len(t)}" for n, (t, _) in self.streams() if len(t)]
        return f"SensorLog({', '.join(parts)})"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SensorLog):
            return NotImplemented
        same_flags = (self.accel_clipped is None) == (other.accel_clipped is None) and (
            self.accel_clipped is None or np.array_equal(self.accel_clipped, other.accel_clipped)  # type: ignore[arg-type]
        )
        return same_flags and all(
            np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
            for (_, a), (_, b) in zip(self.streams(), other.streams(), strict=True)
        )

    __hash__ = None  # type: ignore[assignment]

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Writes the layout of the module docstring (atomically)."""
        with atomic_text(path) as f:
            f.write(_HEADER + "\n")
            w = csv.writer(f, lineterminator="\n")
            w.writerow(["stream", "t", "v0", "v1", "v2"])
            for name, (t, v) in self.streams():
                vals = v.reshape(len(t), max(STREAM_COLUMNS[name], 1))
                pad = [""] * (3 - vals.shape[1])
                for ti, row in zip(t, vals, strict=True):
                    w.writerow([name, f"{ti:.17g}", *(f"{x:.17g}" for x in row), *pad])

    @classmethod
    def from_csv(cls, path: str | os.PathLike[str]) -> SensorLog:
        """Reads the layout of the module docstring; errors name the file line."""
        rows: dict[str, list[list[float]]] = {n: [] for n in STREAM_COLUMNS}
        header_seen = False
        with open(path, newline="") as f:
            for line, text in enumerate(f, start=1):
                if text.startswith("#") or not text.strip():
                    continue
                rec = next(csv.reader([text]))
                if not header_seen:
                    if rec != ["stream", "t", "v0", "v1", "v2"]:
                        raise ValueError(f"{path}: expected header stream,t,v0,v1,v2, got {rec}")
                    header_seen = True
                    continue
                name = rec[0]
                if name not in STREAM_COLUMNS:
                    raise ValueError(
                        f"{path}:{line}: unknown stream {name!r} (allowed: {list(STREAM_COLUMNS)})"
                    )
                n = 1 + max(STREAM_COLUMNS[name], 1)
                try:
                    values = [float(x) for x in rec[1 : 1 + n]]
                except ValueError:
                    raise ValueError(f"{path}:{line}: not a number in {rec}") from None
                if len(values) != n:
                    raise ValueError(f"{path}:{line}: {name} needs {n - 1} value(s), got {rec}")
                rows[name].append(values)
        streams: dict[str, Stream] = {}
        for name, data in rows.items():
            if not data:
                continue
            a = np.array(data)
            order = np.argsort(a[:, 0], kind="stable")
            a = a[order]
            v = a[:, 1] if STREAM_COLUMNS[name] == 0 else a[:, 1:]
            streams[name] = (a[:, 0], v)
        return cls(**streams)
