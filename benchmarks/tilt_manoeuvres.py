"""Tilt in accelerated flight: a physical (specific-force) inclinometer on the synthetic
manoeuvres, estimated with the seed's gravity model (the old rule) and with the
acceleration-compensated model, in both structures, over many seeds.

Run: .venv/bin/python benchmarks/tilt_manoeuvres.py [--seeds 50] [--duration 60]

For each trajectory, model and structure it prints the tilt (roll and pitch) RMS error
against the truth [deg], its spread over seeds, the yaw RMS, the share of attitude NEES
samples inside the two-sided 95 % χ²(3) interval, and the resets by kind. Every sample
after the estimate starts counts, the alignment's transient included.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses

import numpy as np
from scipy.stats import chi2

import helistate
from helistate import rotations

TRAJECTORIES = ("lively", "turn_30", "turn_45", "accelerate_decelerate", "pull_up", "climb_out")
MODELS = ("gravity", "specific_force")
STRUCTURES = ("cascade", "coupled")


def one_run(trajectory: str, model: str, structure: str, seed: int, duration: float) -> dict:
    rec = helistate.synthetic_recording(
        seed, trajectory=trajectory, inclinometer_model="specific_force", duration=duration
    )
    cfg = dataclasses.replace(
        helistate.EstimatorConfig.paper(), inclinometer_model=model, structure=structure
    )
    est = helistate.estimate(rec.sensor_log(), cfg, full_covariance=True)
    idx = est.first_index + np.arange(len(est.t))
    truth = rec.truth_quaternion[idx]
    e = np.degrees(np.angle(np.exp(1j * (est.euler - rotations.to_euler(truth)))))
    err = rotations.attitude_error(truth, est.quaternion)
    p = est.attitude_covariance[:, :3, :3]
    nees = np.einsum("ni,nij,nj->n", err, np.linalg.inv(p), err)
    lo, hi = chi2.ppf([0.025, 0.975], 3)
    return {
        "tilt": float(np.sqrt(np.mean(e[:, 0] ** 2 + e[:, 1] ** 2) / 2.0)),
        "yaw": float(np.sqrt(np.mean(e[:, 2] ** 2))),
        "nees_in_band": float(np.mean((nees >= lo) & (nees <= hi))),
        "resets": collections.Counter(est.resets.kind),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=50)
    ap.add_argument("--duration", type=float, default=60.0)
    args = ap.parse_args()
    print(f"{args.seeds} seeds, {args.duration:g} s, physical inclinometer (specific force)")
    print(
        f"{'trajectory':22s} {'model':15s} {'structure':9s} {'tilt RMS':>9s} {'(max)':>7s}"
        f" {'yaw RMS':>8s} {'NEES in 95%':>11s}  resets"
    )
    for trajectory in TRAJECTORIES:
        for model in MODELS:
            for structure in STRUCTURES:
                runs = [
                    one_run(trajectory, model, structure, s, args.duration)
                    for s in range(args.seeds)
                ]
                tilt = np.array([r["tilt"] for r in runs])
                resets: collections.Counter[str] = collections.Counter()
                for r in runs:
                    resets.update(r["resets"])
                print(
                    f"{trajectory:22s} {model:15s} {structure:9s} {np.mean(tilt):8.3f}°"
                    f" {np.max(tilt):6.2f}° {np.mean([r['yaw'] for r in runs]):7.3f}°"
                    f" {np.mean([r['nees_in_band'] for r in runs]):10.1%}  {dict(resets)}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
