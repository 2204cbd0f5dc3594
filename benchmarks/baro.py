"""Barometric height: what the barometer buys, in simulation and on the shared logs.

Run: .venv/bin/python benchmarks/baro.py [--seeds 20]

1. A flight with GPS height noise of 3 m (the paper's 7 cm horizontally), with and without a
   20 Hz barometer (0.3 m noise, its zero 25 m off, drifting 5 mm/s and walking 0.02 m/√s):
   vertical RMS error against the truth, the mean of the normalised squared error (1 for a
   consistent σ) and the share of samples inside ±3σ, both structures.
2. A take-off from the ground (``climb_out`` from 0 m) and a hover at 1 m, the barometer
   reading low in the downwash (1.5 m at the ground, nothing from 2 m up): vertical error
   with the ground-effect handling (the barometer not used below 2 m above the start) and
   without it.
3. Both helicopters in the closed loop (the paper's manoeuvre, the controller on the truth),
   GPS height 3 m noisy, with and without the barometer.
4. Every shared log with a barometer and GPS, replayed with and without it: vertical RMS
   difference from the autopilot's estimate, and the barometer's samples used.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

import numpy as np

import helistate
from helistate.io import read_log
from helistate.io.pseudo import PseudoConfig
from helistate.replay import replay

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
BARO = {"baro_rate": 20.0, "baro_sigma": 0.3}


def vertical(seed: int, structure: str, baro: bool, trajectory: str, **overrides: float) -> dict:
    sim = {"gps_vertical_sigma": 3.0, "duration": 120.0, "trajectory": trajectory}
    ground_effect = float(overrides.pop("estimator_ground_effect", 0.0))
    sim.update(overrides)
    if baro:
        sim.update(BARO)
    rec = helistate.synthetic_recording(seed, **sim)
    cfg = dataclasses.replace(
        helistate.EstimatorConfig.paper(),
        gps_vertical_sigma=3.0,
        structure=structure,
        baro_sigma=0.3,
        baro_ground_effect_height=ground_effect,
    )
    est = helistate.estimate(rec.sensor_log(), cfg)
    assert est.position is not None and est.position_sigma is not None
    idx = est.first_index + np.arange(len(est.t))
    e = est.position[:, 2] - rec.truth_position[idx, 2]
    z = e / est.position_sigma[:, 2]
    return {
        "rms": float(np.sqrt(np.mean(e**2))),
        "z2": float(np.mean(z**2)),
        "inside": float(np.mean(np.abs(z) <= 3.0)),
    }


def summary(runs: list[dict]) -> str:
    rms = [r["rms"] for r in runs]
    return (
        f"{np.mean(rms):.3f} m (worst {np.max(rms):.2f}) | {np.mean([r['z2'] for r in runs]):.2f}"
        f" | {np.mean([r['inside'] for r in runs]):.1%}"
    )


def flight(seeds: int) -> None:
    print(
        "\n| structure | barometer | vertical RMS | mean z² | inside ±3σ |\n|---|---|---|---|---|"
    )
    for structure in ("cascade", "coupled"):
        for baro in (False, True):
            runs = [vertical(s, structure, baro, "lively") for s in range(seeds)]
            print(f"| {structure} | {'20 Hz' if baro else 'none'} | {summary(runs)} |")


def ground_effect(seeds: int) -> None:
    print(
        "\n| flight | structure | handling | vertical RMS | mean z² | inside ±3σ |"
        "\n|---|---|---|---|---|---|"
    )
    cases = {
        "take-off (climb_out from the ground)": ("climb_out", 0.0),
        "hover at 1 m": ("hover", 1.0),
    }
    for name, (trajectory, clearance) in cases.items():
        for structure in ("cascade", "coupled"):
            for height, label in ((2.0, "not used below 2 m"), (0.0, "none")):
                runs = [
                    vertical(
                        s,
                        structure,
                        True,
                        trajectory,
                        ground_clearance=clearance,
                        estimator_ground_effect=height,
                    )
                    for s in range(seeds)
                ]
                print(f"| {name} | {structure} | {label} | {summary(runs)} |")


def closed_loop(seeds: int) -> None:
    from helistate.scenario import Scenario

    print("\n| vehicle | barometer | vertical RMS | mean z² |\n|---|---|---|---|")
    for vehicle in ("a109", "xcell"):
        for rate in (0.0, 20.0):
            rms, z2 = [], []
            for seed in range(seeds):
                sc = Scenario.from_dict(
                    {
                        "vehicle": vehicle,
                        "sensors": {"gps": {"vertical_sigma": 3.0}, "baro": {"rate": rate}},
                        "estimator": {
                            "gps_vertical_sigma": 3.0,
                            "baro_sigma": 0.3,
                            "baro_ground_effect_height": 0.0,
                        },
                    }
                )
                r = helistate.simulate(sc, "truth", seed)
                e = r.estimate.position[:, 2] - r.truth.position[:, 2]
                # No delays: the fusion horizon's σ (`sigma`) is the estimate's own.
                z = e / r.sigma[:, 5]
                rms.append(float(np.sqrt(np.nanmean(e**2))))
                z2.append(float(np.nanmean(z**2)))
            label = "20 Hz" if rate else "none"
            print(f"| {vehicle} | {label} | {np.mean(rms):.3f} m | {np.mean(z2):.2f} |")


def logs() -> None:
    print(
        "\n| log | barometer | used | vertical RMS vs the autopilot, without → with [m] |"
        "\n|---|---|---|---|"
    )
    for path in sorted(DATA.rglob("*")):
        if path.suffix.lower() not in {".ulg", ".bin", ".px4log", ".log", ".tlog"}:
            continue
        try:
            log = read_log(path)
        except ValueError:  # refused (damaged, IMU too slow): nothing to compare
            continue
        if log.baro is None or len(log.gps_t) == 0:
            continue
        out = []
        used = 0
        for use in (False, True):
            try:
                r = replay(log, pseudo=PseudoConfig(use_baro=use))
            except ValueError:
                out = []
                break
            position = r.metrics.get("vs_autopilot", {}).get("position")
            out.append(None if position is None else position["vertical_rms_m"])
            if use:
                used = int(np.sum(r.estimate.baro.status == 1))
        if not out or None in out:
            continue
        name = path.relative_to(DATA)
        print(f"| `{name}` | {log.baro.source} | {used} | {out[0]:.2f} → {out[1]:.2f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    args = ap.parse_args()
    flight(args.seeds)
    ground_effect(args.seeds)
    closed_loop(args.seeds)
    logs()


if __name__ == "__main__":
    main()
