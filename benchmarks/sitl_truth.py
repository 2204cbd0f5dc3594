"""Replayed public SITL logs against their simulators' truth: our roll, pitch and yaw RMS
difference [deg] for each inclinometer model and structure, beside the autopilot's, with the
IMU rate each log holds and the share of samples with the truth inside our ±3σ.

Run: .venv/bin/python benchmarks/sitl_truth.py [LOG ...]   (default: the SITL logs of
../shared/data). Prints a Markdown table (docs/ACCELERATED_FLIGHT.md holds its last output).
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

from helistate.config import EstimatorConfig
from helistate.io import read_log
from helistate.replay import replay

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
DEFAULT = [
    DATA / "pyulog" / "sample_logging_tagged_and_default_params.ulg",
    DATA / "external" / "yfysiks_sitl_copter_00000002.BIN",
    DATA / "external" / "skapila_sitl_copter_00000006.BIN",
]


def rms(block: dict, axis: str) -> float:  # type: ignore[type-arg]
    return float(block["attitude_deg"][axis]["rms"])


def main() -> None:
    logs = [Path(p) for p in sys.argv[1:]] or DEFAULT
    print(
        "| log | IMU [Hz] | estimator | roll | pitch | yaw | truth inside ±3σ |\n"
        "|---|---|---|---|---|---|---|"
    )
    for path in logs:
        log = read_log(path)
        rate = 1.0 / float(np.median(np.diff(log.imu_t)))
        first = True
        autopilot = None
        for model in ("gravity", "specific_force"):
            for structure in ("cascade", "coupled"):
                cfg = dataclasses.replace(
                    EstimatorConfig.replay(), inclinometer_model=model, structure=structure
                )
                m = replay(log, cfg).metrics
                ours = m["vs_truth"]
                autopilot = m.get("autopilot_vs_truth")
                name = f"`{path.name}`" if first else ""
                hz = f"{rate:.0f}" if first else ""
                first = False
                inside = ours["attitude_inside_3sigma"]["all"]
                print(
                    f"| {name} | {hz} | helistate, {model}, {structure} | "
                    + " | ".join(f"{rms(ours, a):.2f}" for a in ("roll", "pitch", "yaw"))
                    + f" | {inside:.1%} |",
                    flush=True,
                )
        if autopilot is not None:
            print(
                "| | | the autopilot | "
                + " | ".join(f"{rms(autopilot, a):.2f}" for a in ("roll", "pitch", "yaw"))
                + " | |"
            )


if __name__ == "__main__":
    main()
