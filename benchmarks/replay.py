"""End-to-end replay of a one-hour, 250 Hz ULog: reading, pseudo-measurements, estimation.

The log is synthesised by tiling ``../shared/data/pyulog/sample.ulg`` (a real 69 s, 250 Hz
PX4 log) 52 times, each copy's data messages shifted in time by the copies before it (every
ULog data message starts with its uint64 timestamp). Target (issue 16): under 2 s end to end on
one core, reading included. ``--baseline`` also times pyulog reading the same file, in the
same invocation (the reader before issue 16), for a ratio.

Run: .venv/bin/python benchmarks/replay.py [--copies 52]
"""

from __future__ import annotations

import argparse
import struct
import tempfile
import time
from pathlib import Path

import helistate
from helistate.io import pseudo_measurements, read_log

SAMPLE = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "pyulog" / "sample.ulg"


def tile_ulog(src: Path, dst: Path, copies: int) -> None:
    """Header and definitions once, then the data section ``copies`` times, time-shifted."""
    data = src.read_bytes()
    pos = 16
    first_data = None
    messages = []
    while pos + 3 <= len(data):
        size, kind = struct.unpack_from("<HB", data, pos)
        end = pos + 3 + size
        if kind in (ord("D"), ord("L")) and first_data is None:
            first_data = pos
        if first_data is not None:
            messages.append((pos, end, kind))
        pos = end
    assert first_data is not None
    # Shift by the IMU record's span (some topics carry zero or stale timestamps).
    imu = read_log(src).imu_t
    span = round(float(imu[-1] - imu[0]) * 1e6) + 4000  # µs, plus one IMU period
    with open(dst, "wb") as f:
        f.write(data[:first_data])
        for c in range(copies):
            shift = c * span
            for start, end, kind in messages:
                chunk = bytearray(data[start:end])
                if kind == ord("D"):  # header(3) + msg_id(2) + timestamp(8)
                    ts = struct.unpack_from("<Q", chunk, 5)[0]
                    struct.pack_into("<Q", chunk, 5, ts + shift)
                elif kind == ord("L"):  # header(3) + level(1) + timestamp(8)
                    ts = struct.unpack_from("<Q", chunk, 4)[0]
                    struct.pack_into("<Q", chunk, 4, ts + shift)
                f.write(chunk)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--copies", type=int, default=52)
    p.add_argument("--baseline", action="store_true", help="also time pyulog's read")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "hour.ulg"
        tile_ulog(SAMPLE, path, args.copies)
        size = path.stat().st_size / 2**20
        t0 = time.perf_counter()
        log = read_log(path)
        t1 = time.perf_counter()
        sensors = pseudo_measurements(log)
        t2 = time.perf_counter()
        est = helistate.estimate(sensors, helistate.EstimatorConfig.replay())
        t3 = time.perf_counter()
        if args.baseline:
            from pyulog import ULog

            b0 = time.perf_counter()
            ULog(str(path))
            baseline = time.perf_counter() - b0
    print(
        f"{size:.0f} MiB ULog, {log.duration / 60:.1f} min, {len(log.imu_t)} IMU samples "
        f"({len(log.imu_t) / log.duration:.0f} Hz), {len(est.t)} estimates"
    )
    print(
        f"read {t1 - t0:.2f} s + pseudo-measurements {t2 - t1:.2f} s + "
        f"estimate {t3 - t2:.2f} s = {t3 - t0:.2f} s end to end (target < 2 s)"
    )
    if args.baseline:
        print(f"pyulog alone reads it in {baseline:.2f} s: {baseline / (t1 - t0):.1f}x our read")


if __name__ == "__main__":
    main()
