"""DataFlash read speed: the native reader against pymavlink's DFReader (its reference), on
every DataFlash log of ../shared/data and on a one-hour log built by repeating one, in one
run. Both produce the same columns (tests/test_dataflash.py checks them bit for bit); the
figures are MB/s of log read into columns, and the ratio of the two on the same file.

Run: .venv/bin/python benchmarks/dataflash.py [--hour-from NAME] [--skip-pymavlink-hour]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from helistate.io.dataflash import read_messages, read_messages_pymavlink
from helistate.io.readers import _captured_output

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "external"


def speed(read: object, path: Path, repeat: int = 1) -> float:
    """Best MB/s of ``repeat`` reads of ``path``."""
    size = path.stat().st_size / 1e6
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        with _captured_output():
            read(path)  # type: ignore[operator]
        best = min(best, time.perf_counter() - start)
    return size / best


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--hour-from", default="yfysiks_sitl_copter_00000002.BIN")
    p.add_argument("--skip-pymavlink-hour", action="store_true")
    args = p.parse_args()
    print("| log | MB | native [MB/s] | pymavlink [MB/s] | ratio |\n|---|---|---|---|---|")
    logs = sorted(DATA.glob("*.[bB][iI][nN]"))
    with tempfile.TemporaryDirectory() as tmp:
        source = DATA / args.hour_from
        # One hour of that flight: the whole file repeated (its FMT messages again each time).
        m, _, _, _ = read_messages(source)
        seconds = (m["IMU"]["TimeUS"][-1] - m["IMU"]["TimeUS"][0]) * 1e-6
        copies = max(1, round(3600.0 / seconds))
        hour = Path(tmp) / f"hour_of_{source.stem}.bin"
        hour.write_bytes(source.read_bytes() * copies)
        for path in [*logs, hour]:
            mb = path.stat().st_size / 1e6
            ours = speed(read_messages, path, repeat=3)
            if path == hour and args.skip_pymavlink_hour:
                theirs = float("nan")
            else:
                theirs = speed(read_messages_pymavlink, path)
            print(
                f"| `{path.name}` | {mb:.1f} | {ours:.0f} | {theirs:.1f} | {ours / theirs:.0f}× |",
                flush=True,
            )


if __name__ == "__main__":
    main()
