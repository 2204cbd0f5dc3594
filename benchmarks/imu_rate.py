"""Attitude error against the logged IMU rate: a manoeuvring synthetic flight (roll ±30° at
0.4 Hz, pitch ±20° at 0.25 Hz, yaw ±90° at 0.03 Hz: up to 75°/s, as a multirotor or a
helicopter flies a brisk pattern) recorded at 400 Hz and logged at lower rates the way real
logs hold them (one sample per period, not an average), replayed as a log is
(``helistate.replay`` on ``synthetic_flight_log``) and scored against the truth.

This sets ``helistate.io.imu_rate``'s minimum rate and its warning's figures.
Run: .venv/bin/python benchmarks/imu_rate.py [--seeds N]   (prints a Markdown table)
"""

from __future__ import annotations

import argparse

import numpy as np

from helistate.io.imu_rate import MANOEUVRING, study_point

RATES = (8.0, 10.0, 12.5, 16.0, 20.0, 25.0, 33.3, 50.0, 100.0, 200.0, 400.0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=5)
    args = p.parse_args()
    print(f"manoeuvre: {MANOEUVRING}")
    print(
        "| IMU rate [Hz] | roll RMS [deg] | pitch RMS [deg] | yaw RMS [deg] "
        "| worst axis, max over seeds |"
    )
    print("|---|---|---|---|---|")
    for rate in RATES:
        rows = np.array([study_point(rate, seed) for seed in range(args.seeds)])
        mean = rows.mean(axis=0)
        print(
            f"| {rate:g} | {mean[0]:.2f} | {mean[1]:.2f} | {mean[2]:.2f} | {rows.max():.2f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
