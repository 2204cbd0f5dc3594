"""The controller's Riccati solve beside SciPy's, and the paper scenario in closed loop.

Run: .venv/bin/python benchmarks/closed_loop.py [--repeats 200]
Targets (issue: campaigns): the warm CARE solve at the controller's size (n = 12, m = 4) and
tolerance ≤ 15 µs (criterion: ``cargo bench --bench care``); the paper scenario in closed loop
≥ 600× real time per core (criterion: ``cargo bench --bench closed_loop``).

Here both are timed from Python in the same run, so ratios are fair: ``helistate.care``
cold (sign function) and warm (Newton–Kleinman from the solution of a problem 1 % away, as
the controller runs it) against ``scipy.linalg.solve_continuous_are`` on the same random
stabilisable system, and ``helistate.simulate`` on the paper scenario, whose real-time
factor is printed. Times are best-of-5 medians; the machine is noisy.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

import numpy as np
import scipy.linalg

import helistate


def best_median(f: object, repeats: int) -> float:
    """Best of five medians of ``repeats`` calls [s]."""
    call = f  # type: ignore[assignment]
    medians = []
    for _ in range(5):
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            call()  # type: ignore[operator]
            times.append(time.perf_counter() - t0)
        medians.append(statistics.median(times))
    return min(medians)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--repeats", type=int, default=200)
    args = p.parse_args()
    rng = np.random.default_rng(3)
    n, m = 12, 4
    a = rng.standard_normal((n, n))
    b = rng.standard_normal((n, m))
    q = np.eye(n)
    r = 0.5 * np.eye(m)
    ours = best_median(lambda: helistate.care(a, b, q, r), args.repeats)
    x0 = helistate.care(a, b, q, r).x
    a2 = 1.01 * a  # the next frame's problem: A moved by 1 %
    warm = best_median(lambda: helistate.care(a2, b, q, r, initial=x0), args.repeats)
    tol = helistate.Scenario.paper().controller.riccati_tolerance
    warm_ctl = best_median(
        lambda: helistate.care(a2, b, q, r, initial=x0, tolerance=tol), args.repeats
    )
    theirs = best_median(lambda: scipy.linalg.solve_continuous_are(a, b, q, r), args.repeats)
    # A large cold solve (issue: no silent garbage): n = 200, m = 50, Q spanning 8 decades.
    big = np.random.default_rng(0)
    a_big = big.standard_normal((200, 200)) / np.sqrt(200)
    b_big = big.standard_normal((200, 50)) / np.sqrt(200)
    q_big, r_big = np.diag(np.logspace(-4, 4, 200)), np.eye(50)
    ours_big = best_median(lambda: helistate.care(a_big, b_big, q_big, r_big), 1)
    theirs_big = best_median(
        lambda: scipy.linalg.solve_continuous_are(a_big, b_big, q_big, r_big), 1
    )
    sc = helistate.Scenario.paper()
    run = best_median(lambda: helistate.simulate(sc, "filter", 0), 3)
    result = {
        "care_cold_12x4_us": ours * 1e6,
        "scipy_care_12x4_us": theirs * 1e6,
        "care_warm_12x4_us": warm * 1e6,
        "care_warm_12x4_controller_tolerance_us": warm_ctl * 1e6,
        "scipy_over_ours_cold": theirs / ours,
        "scipy_over_ours_warm": theirs / warm,
        "scipy_over_ours_warm_controller_tolerance": theirs / warm_ctl,
        "care_cold_200x50_s": ours_big,
        "scipy_care_200x50_s": theirs_big,
        "ours_over_scipy_200x50": ours_big / theirs_big,
        "paper_closed_loop_s": run,
        "paper_real_time_factor": sc.duration / run,
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
