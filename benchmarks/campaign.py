"""Campaign scaling: the paper scenario's runs on a Dask LocalCluster of 1 and of 2 worker
processes (and in-process, serial), in one invocation so the ratios are fair.

Run: .venv/bin/python benchmarks/campaign.py [--runs 200]
Targets (issue: campaigns): 2 workers ≥ 1.7× the runs per second of 1; a campaign of 10⁴
paper runs in under 10 minutes on this 2-core machine (projected here from the steady rate
plus the cluster's start-up, or measured with --runs 10000).

Each configuration writes its own store in a temporary folder; the wall time includes the
cluster's start-up and the Parquet writes, i.e. what a user waits for.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from helistate.campaign import CampaignSpec, load_campaign, run_campaign
from helistate.scenario import Scenario


def timed(spec: CampaignSpec, out: Path, **kw: object) -> tuple[float, float]:
    """Wall time of the whole campaign, and the steady rate [runs/s]: runs finished after
    the first batch over the time since it (the cluster's start-up and each worker's first
    imports left out)."""
    marks: list[tuple[float, int]] = []
    t0 = time.perf_counter()
    run_campaign(
        spec,
        out,
        progress=lambda done, _total: marks.append((time.perf_counter(), done)),
        **kw,  # type: ignore[arg-type]
    )
    wall = time.perf_counter() - t0
    (t_first, n_first), (t_last, n_last) = marks[0], marks[-1]
    return wall, (n_last - n_first) / (t_last - t_first)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--runs", type=int, default=200)
    p.add_argument("--batch", type=int, default=None, help="runs per task (default: auto)")
    p.add_argument("--repeats", type=int, default=3, help="alternated rounds; best kept")
    args = p.parse_args()
    spec = CampaignSpec(base=Scenario.paper(), seeds=args.runs, entropy=2026)
    walls: dict[str, list[float]] = {"serial": [], "one": [], "two": []}
    rates: dict[str, list[float]] = {"serial": [], "one": [], "two": []}
    options = {
        "serial": {"serial": True},
        "one": {"workers": 1},
        "two": {"workers": 2},
    }
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        # Alternated, and the best of each kept: the machine's noise hits all alike.
        for k in range(args.repeats):
            for name, kw in options.items():
                wall, rate = timed(spec, root / f"{name}{k}", batch_size=args.batch, **kw)
                walls[name].append(wall)
                rates[name].append(rate)
        stored = len(load_campaign(root / "two0"))
        run_wall = float(load_campaign(root / "serial0")["wall_time_s"].min())
    one, two = min(walls["one"]), min(walls["two"])
    rate_two = max(rates["two"])
    result = {
        "runs": args.runs,
        "repeats": args.repeats,
        "stored": stored,
        "wall_s": walls,
        "best_one_worker_s": one,
        "best_two_workers_s": two,
        "two_over_one": one / two,
        "steady_runs_per_s": rates,
        "steady_two_over_one": max(rates["two"]) / max(rates["one"]),
        "runs_per_s_two_workers": args.runs / two,
        "fastest_simulate_s_per_run": run_wall,
        "real_time_factor_per_core": spec.base.duration / run_wall,
        "projected_10k_runs_two_workers_min": (two - args.runs / rate_two + 1e4 / rate_two) / 60.0,
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
