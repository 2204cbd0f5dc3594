"""Command line: ``helistate paper --out DIR`` and friends. Each command prints what it wrote."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path

from helistate import __version__
from helistate._io import atomic_text


def _paper(args: argparse.Namespace) -> int:
    from helistate.experiments import run_estimation_experiment
    from helistate.plots import position_velocity_figure, quaternion_figure

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(
        f"[1/3] both filters on a synthetic flight, seed {args.seed}, {args.duration:g} s ...",
        flush=True,
    )
    x = run_estimation_experiment(seed=args.seed, duration=args.duration)
    print("[2/3] figures ...", flush=True)
    written = [out / "fig2_quaternion.png", out / "fig3_position_velocity.png"]
    quaternion_figure(x, written[0])
    position_velocity_figure(x, written[1])
    print("[3/3] metrics ...", flush=True)
    metrics = {"version": __version__, **x.metrics}
    path = out / "metrics.json"
    with atomic_text(path) as f:
        json.dump(metrics, f, indent=2, sort_keys=True)
    written.append(path)
    e = x.metrics["estimation"]
    for key, unit in [
        ("attitude_rms_deg", "deg"),
        ("position_rms_m", "m"),
        ("velocity_rms_mps", "m/s"),
    ]:
        print(
            f"{key:>18}: filter {e['filter'][key]:9.4f}  dead reckoning "
            f"{e['dead_reckoning'][key]:12.4f}  raw sensors {e['sensors'][key]:8.4f}  [{unit}]"
        )
    for p in written:
        print(f"wrote {p}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``helistate`` command."""
    p = argparse.ArgumentParser(prog="helistate", description=__doc__)
    p.add_argument("--version", action="version", version=f"helistate {__version__}")
    sub = p.add_subparsers(dest="command", required=True)
    paper = sub.add_parser("paper", help="reproduce the seed's experiments into a folder")
    paper.add_argument("--out", default="out/paper", help="output folder (default out/paper)")
    paper.add_argument("--seed", type=int, default=0, help="noise seed (default 0)")
    paper.add_argument("--duration", type=float, default=120.0, help="length [s] (default 120)")
    paper.set_defaults(func=_paper)
    args = p.parse_args(argv)
    try:
        return int(args.func(args))
    except ValueError as e:
        print(f"helistate: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
