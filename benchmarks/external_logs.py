"""Every public log of ../shared/data/external (and the damaged ones) replayed with defaults:
the reference the log's autopilot gave, the declination used and its source, our roll, pitch
and yaw RMS difference from the autopilot (and from the truth, for SITL logs), or the one-line
reason a log was refused.

Run: .venv/bin/python benchmarks/external_logs.py   (prints a Markdown table; docs/LOGS.md
holds its last output)
"""

from __future__ import annotations

import sys
from pathlib import Path

from helistate.io import LogError, read_log
from helistate.replay import replay

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"


def rms(block: dict, axis: str) -> str:  # type: ignore[type-arg]
    return f"{block['attitude_deg'][axis]['rms']:.2f}"


def main() -> None:
    logs = [Path(p) for p in sys.argv[1:]] or sorted(
        p
        for d in ("external", "damaged")
        for p in (DATA / d).iterdir()
        if p.suffix != ".md" and not p.name.startswith("LICENSE")
    )
    print(
        "| log | reference | declination | vs autopilot roll / pitch / yaw [deg] "
        "| vs truth | autopilot vs truth |\n|---|---|---|---|---|---|"
    )
    for path in logs:
        try:
            r = replay(read_log(path))
        except (LogError, ValueError) as e:
            print(f"| `{path.name}` | refused: {str(e).split(': ', 1)[-1]} | | | | |", flush=True)
            continue
        m = r.metrics
        h = m["heading"]
        cells = []
        for key in ("vs_autopilot", "vs_truth", "autopilot_vs_truth"):
            b = m.get(key)
            cells.append(" / ".join(rms(b, a) for a in ("roll", "pitch", "yaw")) if b else "–")
        ref = m["references"].get("autopilot", "–")
        print(
            f"| `{path.name}` | {ref} | {h['declination_deg']:.2f}° ({h['declination_source']}) | "
            + " | ".join(cells)
            + " |",
            flush=True,
        )


if __name__ == "__main__":
    main()
