"""Monte Carlo consistency of the filters in the closed loop: one scenario over many seeds,
NEES averaged over the seeds at each IMU sample and compared with its χ² interval."""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from helistate import _native
from helistate._arrays import FloatArray
from helistate.scenario import Scenario
from helistate.simulate import Feedback, simulate

#: Degrees of freedom of the two NEES columns of a run: attitude [δθ, δb], position [δr, δu].
NEES_DOF = (6, 6)


@dataclass(frozen=True)
class MonteCarlo:
    """``anees[k, j]``: NEES of filter ``j`` (0 attitude, 1 position) averaged over the seeds
    at sample ``t[k]``; ``band[j]`` its two-sided ``probability`` χ² interval; ``run_anees[i, j]``
    run ``i``'s own NEES averaged over its samples after ``settle``; ``summary`` the numbers for
    ``montecarlo.json``.

    A run's NEES is correlated over seconds, so the per-sample χ² band says little about the
    time average. The runs are independent, though: the spread of ``run_anees`` over the runs
    gives the standard error of the time-averaged ANEES (``summary[name]["anees_standard_error"]``),
    which accounts for that correlation."""

    t: FloatArray
    anees: FloatArray
    band: tuple[tuple[float, float], tuple[float, float]]
    run_anees: FloatArray
    summary: dict[str, Any]


#: Seeds per executor task.
_BATCH = 5


def nees_of_seeds(
    scenario: dict[str, Any], feedback: Feedback, seeds: list[int]
) -> dict[int, tuple[FloatArray, FloatArray]]:
    """``{seed: (t, nees)}`` of closed-loop runs of ``scenario`` (one executor task)."""
    sc = Scenario.from_dict(scenario)
    out = {}
    for seed in seeds:
        r = simulate(sc, feedback, seed)
        out[seed] = (r.t, r.nees)
    return out


def run_monte_carlo(
    scenario: Scenario,
    runs: int = 30,
    first_seed: int = 0,
    feedback: Feedback = "filter",
    settle: float = 1.0,
    probability: float = 0.95,
    progress: Callable[[str], None] | None = None,
    *,
    serial: bool = True,
    scheduler: str | None = None,
    workers: int | None = None,
) -> MonteCarlo:
    """Runs ``scenario`` with seeds ``first_seed … first_seed + runs − 1``. Samples before
    ``settle`` [s] are left out of the summary (the filters' initial transient).

    The runs go through the campaign executor (:func:`helistate.campaign.execute`): in this
    process by default, on a local Dask cluster with ``serial=False`` (``workers``
    processes), or on the cluster at ``scheduler``; every way gives the same result."""
    if runs < 2:
        raise ValueError(f"runs: value {runs} is out of range (allowed: >= 2)")
    if not 0.0 < probability < 1.0:
        raise ValueError(f"probability: value {probability} is out of range (allowed: (0, 1))")
    from helistate.campaign import execute

    say = progress or (lambda _line: None)
    seeds = [first_seed + i for i in range(runs)]
    groups = [seeds[i : i + _BATCH] for i in range(0, runs, _BATCH)]
    doc = scenario.to_dict()
    by_seed: dict[int, tuple[FloatArray, FloatArray]] = {}
    tasks = [(doc, feedback, g) for g in groups]
    finished = execute(nees_of_seeds, tasks, serial=serial, scheduler=scheduler, workers=workers)
    with contextlib.closing(finished):
        for done in finished:
            by_seed.update(done)
            say(f"{len(by_seed)}/{runs} runs done ...")
    t = by_seed[first_seed][0]
    stacked = np.stack([by_seed[seed][1] for seed in seeds])
    anees: FloatArray = np.mean(stacked, axis=0)
    tail = (1.0 - probability) / 2.0
    bands = tuple(
        (
            _native.chi2_quantile(tail, dof * runs) / runs,
            _native.chi2_quantile(1.0 - tail, dof * runs) / runs,
        )
        for dof in NEES_DOF
    )
    k = t >= settle
    run_anees: FloatArray = np.mean(stacked[:, k, :], axis=1)
    summary: dict[str, Any] = {
        "runs": runs,
        "first_seed": first_seed,
        "feedback": feedback,
        "settle_s": settle,
        "probability": probability,
    }
    for j, name in enumerate(("attitude", "position")):
        lo, hi = bands[j]
        a = anees[k, j]
        summary[name] = {
            "dof": NEES_DOF[j],
            "anees": float(np.mean(a)),
            "anees_standard_error": float(np.std(run_anees[:, j], ddof=1) / np.sqrt(runs)),
            "band": [lo, hi],
            "fraction_inside": float(np.mean((a > lo) & (a < hi))),
            "fraction_above": float(np.mean(a >= hi)),
        }
    return MonteCarlo(t, anees, (bands[0], bands[1]), run_anees, summary)
