"""Checks one firmware run against the host run of the same scalar and reports its cost.

    python3 embedded/compare.py SCALAR FIRMWARE_OUTPUT HOST_OUTPUT FIRMWARE_ELF [FULL_OUTPUT]

Every ``estimate …`` value of the firmware must equal the host's to a relative 1e-5 in f32
and 1e-12 in f64 (counts exactly). The host run (the firmware's code: the core without its
optional features) must equal FULL_OUTPUT, the host run of the core with its default
features and the paper's configuration, exactly. Prints the firmware's own lines
(instructions per IMU sample, navigator and stack bytes) and its flash: the whole image, the
log compiled into it, and the estimator's part (helistate-core, nalgebra, libm and the
compiler's soft-float and memory routines, from the symbol sizes ``nm`` lists). Exits 1 on a
mismatch.
"""

from __future__ import annotations

import math
import re
import subprocess
import sys

TOLERANCE = {"f32": 1e-5, "f64": 1e-12}
#: Symbols counted as the estimator's flash: the core and what it links (the replay function
#: too, which the navigator's calls are inlined into; its own loop is a few dozen bytes).
ESTIMATOR = (
    "helistate_core",
    "helistate_embedded_replay::replay",
    "nalgebra",
    "libm",
    "compiler_builtins",
    "__aeabi",
    "__",
)
#: The firmware's own symbols among those prefixes: the vector table (cortex-m-rt) and the
#: panic handler.
FIRMWARE = ("__EXCEPTIONS", "__INTERRUPTS", "__RESET_VECTOR", "__rustc::")


def estimate(path: str) -> dict[str, list[str]]:
    """``estimate NAME: v …`` lines of an output, by name."""
    out: dict[str, list[str]] = {}
    with open(path, encoding="utf-8") as f:
        for line in f:
            m = re.match(r"estimate ([a-z_]+): ?(.*)", line.strip())
            if m:
                out[m.group(1)] = m.group(2).split()
    return out


def flash(elf: str) -> tuple[int, int, int]:
    """Bytes of the image in flash, of the log's tables, and of the estimator's code."""
    sections = subprocess.run(["readelf", "-SW", elf], capture_output=True, text=True, check=True)
    image = 0
    for line in sections.stdout.splitlines():
        m = re.search(r"\]\s+(\.\S+)\s+\S+\s+[0-9a-f]+\s+[0-9a-f]+\s+([0-9a-f]+)", line)
        if m and m.group(1) in (".vector_table", ".text", ".rodata", ".data"):
            image += int(m.group(2), 16)
    symbols = subprocess.run(["nm", "-S", "-C", elf], capture_output=True, text=True, check=True)
    log = estimator = 0
    for line in symbols.stdout.splitlines():
        parts = line.split(None, 3)
        if len(parts) < 4:
            continue
        size, name = int(parts[1], 16), parts[3].lstrip("<")
        if "helistate_embedded_replay::log::" in name:
            log += size
        elif name.startswith(ESTIMATOR) and not name.startswith(FIRMWARE):
            estimator += size
    return image, log, estimator


def mismatches(
    fw: dict[str, list[str]],
    ho: dict[str, list[str]],
    tol: float,
    names: tuple[str, str] = ("firmware", "host"),
) -> tuple[float, list[str]]:
    """The worst relative difference of the firmware's estimate from the host's, and every
    value beyond ``tol`` (counts must be equal, and both must print the same quantities).
    ``names`` are the two runs' names in the messages."""
    a_name, b_name = names
    if not fw or fw.keys() != ho.keys():
        return math.inf, [f"the {a_name} printed {sorted(fw)}, the {b_name} {sorted(ho)}"]
    worst, failed = 0.0, []
    for name, values in ho.items():
        if name == "counts":
            if fw[name] != values:
                failed.append(f"counts: {a_name} {fw[name]}, {b_name} {values}")
            continue
        if len(fw[name]) != len(values):
            failed.append(f"{name}: {a_name} {fw[name]}, {b_name} {values}")
            continue
        for i, (a, b) in enumerate(zip(map(float, fw[name]), map(float, values), strict=True)):
            rel = abs(a - b) / max(abs(a), abs(b), 1e-300)
            if not rel <= tol:  # NaN fails too
                failed.append(f"{name}[{i}]: {a_name} {a!r}, {b_name} {b!r} (relative {rel:.1e})")
            worst = max(worst, rel) if rel == rel else math.inf
    return worst, failed


def main(scalar: str, firmware: str, host: str, elf: str, full: str | None = None) -> int:
    """Checks the firmware's output against the host's (and, given ``full``, the host's
    against the host run of the core with its default features: exactly), prints the flash
    figures, and returns the exit status."""
    with open(firmware, encoding="utf-8") as f:
        lines = f.read().splitlines()
    for line in lines:
        if not line.startswith("estimate "):
            print(line)
    tol = TOLERANCE[scalar]
    worst, failed = mismatches(estimate(firmware), estimate(host), tol)
    image, log, estimator = flash(elf)
    print(
        f"flash bytes ({scalar}): {image} in all, of which the log {log}, the estimator {estimator}"
    )
    print(
        f"firmware equals host ({scalar}): worst relative difference {worst:.1e}"
        f" (allowed {tol:.0e})"
    )
    if full is not None:
        names = ("stripped core", "full core")
        _, stripped = mismatches(estimate(host), estimate(full), 0.0, names)
        print(
            f"stripped core equals full core ({scalar}): "
            + ("bit-identical" if not stripped else f"{len(stripped)} values differ")
        )
        failed += stripped
    for message in failed:
        print(f"{scalar}: {message}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:]))
