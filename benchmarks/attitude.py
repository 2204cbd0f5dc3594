"""Times the batch attitude filter against the FilterPy + NumPy version on the same data.

Run: .venv/bin/python benchmarks/attitude.py [--duration 120]
Target (issue: attitude filter): the batch call ≥ 100× faster than FilterPy.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import filterpy_reference

import helistate
from helistate import rotations


def best_of(n: int, f):  # type: ignore[no-untyped-def]
    times, out = [], None
    for _ in range(n):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return min(times), out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--duration", type=float, default=120.0)
    args = p.parse_args()
    rec = helistate.synthetic_attitude(seed=0, duration=args.duration)
    cfg = helistate.EstimatorConfig.paper()
    n = len(rec.gyro_t)

    t_rust, est = best_of(5, lambda: helistate.estimate_attitude(**rec.sensors, config=cfg))
    t_py, q_py = best_of(1, lambda: filterpy_reference.run_attitude(rec, cfg))

    def rms_deg(q: np.ndarray) -> float:
        e = rotations.attitude_error(rec.truth_quaternion, q)
        return float(np.degrees(np.sqrt(np.mean(np.sum(e * e, axis=1)))))

    print(f"{n} gyro samples, {len(rec.inclinometer_t)} inclinometer, {len(rec.compass_t)} compass")
    print(
        f"helistate batch : {t_rust * 1e3:9.2f} ms  ({n / t_rust / 1e6:6.2f} M gyro samples/s)"
        f"  attitude RMS {rms_deg(est.quaternion):.4f} deg"
    )
    print(
        f"FilterPy + NumPy: {t_py * 1e3:9.2f} ms  ({n / t_py / 1e6:6.4f} M gyro samples/s)"
        f"  attitude RMS {rms_deg(q_py):.4f} deg"
    )
    print(f"speed-up: {t_py / t_rust:.0f}x")


if __name__ == "__main__":
    main()
