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
    from helistate.experiments import run_attitude_experiment
    from helistate.plots import quaternion_figure

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"[1/2] attitude filter, seed {args.seed}, {args.duration:g} s ...", flush=True)
    x = run_attitude_experiment(seed=args.seed, duration=args.duration)
    print("[2/2] figures ...", flush=True)
    fig = out / "fig2_quaternion.png"
    quaternion_figure(x, fig)
    metrics = {"version": __version__, "estimation": {"attitude": x.metrics}}
    path = out / "metrics.json"
    with atomic_text(path) as f:
        json.dump(metrics, f, indent=2, sort_keys=True)
    rms = x.metrics["attitude_rms_deg"]
    print(
        "attitude RMS error [deg]: "
        f"filter {rms['filter']:.3f}, dead reckoning {rms['dead_reckoning']:.3f}, "
        f"raw sensors {rms['sensors']:.3f}"
    )
    print(f"wrote {fig}")
    print(f"wrote {path}")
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
