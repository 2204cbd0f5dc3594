"""Monte Carlo campaigns: a base scenario, sweeps over any of its fields (the estimator's
included) by their schema names, seeds per point, one or more feedback sources; run on Dask
(a local cluster of processes by default, or any scheduler), or in-process; every finished
batch of runs stored at once in a Parquet dataset (:mod:`helistate.campaign_store`), so an
interrupted campaign resumes where it stopped.

A campaign file::

    [campaign]
    seeds = 20                 # runs per sweep point and feedback source
    entropy = 2026             # root of numpy.random.SeedSequence; every run's seed spawns from it
    feedback = ["filter"]      # any of truth, sensors, dead_reckoning, filter
    combine = "cross"          # sweeps crossed (every combination) or "zip" (side by side)
    scenario = "base.toml"     # optional: a scenario file (beside this one) as the base

    [[sweep]]
    field = "sensors.gps.sigma"          # a dotted schema path of the scenario
    values = [0.05, 0.5]                 # a list, or
    # grid = { start = 0.05, stop = 0.5, num = 4, log = false }

    [scenario]                 # optional: overrides of the base, as in a scenario file
    duration = 10.0

Seeds come from ``SeedSequence(entropy).spawn(total)`` in the order of the expanded runs and
are passed to each run explicitly, so serial, local and cluster campaigns give the same rows
(all but the measured wall time).
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import itertools
import json
import math
import os
import re
import time
from collections.abc import Callable, Generator, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from helistate import _native
from helistate._io import read_config_toml
from helistate.scenario import Scenario
from helistate.simulate import FEEDBACKS, SimulationError, simulate

#: Probability inside the per-step NEES band of one run, and the start-up left out of ANEES.
BAND_PROBABILITY = 0.95
SETTLE_S = 1.0
#: NEES time series are stored every this many IMU samples (10 Hz at the paper's 100 Hz).
NEES_STRIDE = 10
#: Degrees of freedom of the attitude ([δθ, δb]) and position ([δr, δu]) NEES.
NEES_DOF = (6, 6)


@dataclass(frozen=True)
class Sweep:
    """One swept scenario field and its values."""

    field: str
    values: tuple[Any, ...]


@dataclass(frozen=True)
class CampaignSpec:
    """What a campaign runs: ``base`` swept by ``sweeps`` (crossed or zipped), ``seeds`` runs
    per point and feedback source, seeds spawned from ``entropy``."""

    base: Scenario
    sweeps: tuple[Sweep, ...] = ()
    seeds: int = 10
    entropy: int = 0
    feedback: tuple[str, ...] = ("filter",)
    combine: str = "cross"

    def __post_init__(self) -> None:
        if not (isinstance(self.seeds, int) and self.seeds >= 1):
            raise ValueError(
                f"campaign.seeds: value {self.seeds!r} is out of range (allowed: >= 1)"
            )
        if not (isinstance(self.entropy, int) and self.entropy >= 0):
            raise ValueError(f"campaign.entropy: value {self.entropy!r} must be an integer >= 0")
        for fb in self.feedback:
            if fb not in FEEDBACKS:
                raise ValueError(
                    f"campaign.feedback: unknown value {fb!r} (allowed: {list(FEEDBACKS)})"
                )
        if not self.feedback:
            raise ValueError("campaign.feedback: give at least one feedback source")
        if self.combine not in ("cross", "zip"):
            raise ValueError(f"campaign.combine: {self.combine!r} is not 'cross' or 'zip'")
        if self.combine == "zip" and len({len(s.values) for s in self.sweeps}) > 1:
            lengths = {s.field: len(s.values) for s in self.sweeps}
            raise ValueError(f"campaign.combine = 'zip' needs sweeps of one length, got {lengths}")
        names = [s.field for s in self.sweeps]
        if len(set(names)) != len(names):
            raise ValueError(f"sweep: a field is swept twice ({names})")
        for point in self.points():  # every point must be a valid scenario; errors name the field
            point_scenario(self.base, point)

    def points(self) -> list[dict[str, Any]]:
        """Every sweep point as ``{field: value}`` (one empty point without sweeps)."""
        if not self.sweeps:
            return [{}]
        columns = [[(s.field, v) for v in s.values] for s in self.sweeps]
        combos = (
            itertools.product(*columns) if self.combine == "cross" else zip(*columns, strict=True)
        )
        return [dict(c) for c in combos]

    def runs(self) -> list[RunSpec]:
        """The expanded runs: point × feedback × replicate, each with its spawned seed."""
        keys = [
            (p, point, fb, k)
            for p, point in enumerate(self.points())
            for fb in self.feedback
            for k in range(self.seeds)
        ]
        children = np.random.SeedSequence(self.entropy).spawn(len(keys))
        out = []
        for run, ((p, point, fb, k), child) in enumerate(zip(keys, children, strict=True)):
            seed = int(child.generate_state(1, dtype=np.uint64)[0])
            out.append(RunSpec(run, p, k, fb, seed, tuple(point.items())))
        return out

    def fingerprint(self) -> str:
        """A hash of everything that decides the runs' results, to refuse resuming a store
        with a different campaign."""
        doc = {
            "base": self.base.to_dict(),
            "sweeps": [[s.field, list(s.values)] for s in self.sweeps],
            "seeds": self.seeds,
            "entropy": self.entropy,
            "feedback": list(self.feedback),
            "combine": self.combine,
        }
        text = json.dumps(doc, sort_keys=True, default=list)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> CampaignSpec:
        """Reads a campaign file (module docstring)."""
        return cls.from_dict(read_config_toml(path), Path(path).parent)

    @classmethod
    def from_dict(cls, doc: dict[str, Any], folder: Path | None = None) -> CampaignSpec:
        """From the campaign file's tables; ``folder`` resolves a base scenario path."""
        unknown = set(doc) - {"campaign", "sweep", "scenario"}
        if unknown:
            raise ValueError(
                f"unknown table(s) {sorted(unknown)} (allowed: campaign, sweep, scenario)"
            )
        c = dict(doc.get("campaign", {}))
        allowed = {"seeds", "entropy", "feedback", "combine", "scenario"}
        if set(c) - allowed:
            raise ValueError(
                f"campaign: unknown key(s) {sorted(set(c) - allowed)} (allowed: {sorted(allowed)})"
            )
        base_path = c.pop("scenario", None)
        if base_path is not None:
            base = Scenario.from_toml((folder or Path(".")) / base_path)
        else:
            base = Scenario.paper(doc.get("scenario", {}).get("vehicle", "a109"))
        if "scenario" in doc:
            base = Scenario.from_dict(_merge(base.to_dict(), doc["scenario"]))
        feedback = c.get("feedback", ["filter"])
        if isinstance(feedback, str):
            feedback = [feedback]
        sweeps = tuple(_sweep(i, s) for i, s in enumerate(doc.get("sweep", [])))
        return cls(
            base=base,
            sweeps=sweeps,
            seeds=c.get("seeds", 10),
            entropy=c.get("entropy", 0),
            feedback=tuple(feedback),
            combine=c.get("combine", "cross"),
        )


def _sweep(i: int, s: dict[str, Any]) -> Sweep:
    where = f"sweep[{i}]"
    if set(s) - {"field", "values", "grid"} or "field" not in s:
        raise ValueError(f"{where}: needs 'field' and one of 'values' or 'grid', got {sorted(s)}")
    if ("values" in s) == ("grid" in s):
        raise ValueError(f"{where} ({s['field']}): give exactly one of 'values' or 'grid'")
    if "values" in s:
        values = tuple(s["values"])
    else:
        g = s["grid"]
        try:
            start, stop, num = float(g["start"]), float(g["stop"]), int(g["num"])
        except (KeyError, TypeError, ValueError):
            raise ValueError(
                f"{where}.grid: needs start, stop and num (and optionally log)"
            ) from None
        if num < 1:
            raise ValueError(f"{where}.grid.num: value {num} is out of range (allowed: >= 1)")
        space = np.geomspace if g.get("log", False) else np.linspace
        values = tuple(float(v) for v in space(start, stop, num))
    if not values:
        raise ValueError(f"{where} ({s['field']}): no values")
    return Sweep(str(s["field"]), values)


def _merge(base: dict[str, Any], changes: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in changes.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = v
    return out


def point_scenario(base: Scenario, point: dict[str, Any]) -> Scenario:
    """``base`` with each dotted field of ``point`` set; errors name the field."""
    doc = base.to_dict()
    for path, value in point.items():
        node = doc
        parts = path.split(".")
        for part in parts[:-1]:
            if not isinstance(node.get(part), dict):
                raise ValueError(f"sweep field {path!r}: {part!r} is not a table of the scenario")
            node = node[part]
        if parts[-1] not in node:
            raise ValueError(f"sweep field {path!r}: no such field (have {sorted(node)})")
        node[parts[-1]] = value
    try:
        return Scenario.from_dict(doc)
    except ValueError as e:
        raise ValueError(f"sweep point {point}: {e}") from None


@dataclass(frozen=True)
class RunSpec:
    """One run of a campaign: its index, sweep point, replicate, feedback and seed."""

    run: int
    point: int
    replicate: int
    feedback: str
    seed: int
    values: tuple[tuple[str, Any], ...]


_DIVERGED_AT = re.compile(r"at t = ([0-9.eE+-]+) s")


def run_one(sc: Scenario, spec: RunSpec) -> tuple[dict[str, Any], dict[str, Any]]:
    """One run of ``sc`` (its sweep point's scenario): its row of the results table and its
    NEES series (every :data:`NEES_STRIDE`-th sample). A diverged run is a row with
    ``diverged`` and its time."""
    from helistate.paper import estimation_metrics

    row: dict[str, Any] = {
        "run": spec.run,
        "point": spec.point,
        "replicate": spec.replicate,
        "feedback": spec.feedback,
        "seed": spec.seed,
        **{f"value.{k}": v for k, v in spec.values},
    }
    start = time.perf_counter()
    try:
        r = simulate(sc, spec.feedback, spec.seed)  # type: ignore[arg-type]
    except SimulationError as e:
        m = _DIVERGED_AT.search(str(e))
        row.update(_empty_metrics())
        row.update(diverged=True, diverged_at_s=float(m.group(1)) if m else math.nan, error=str(e))
        row["wall_time_s"] = time.perf_counter() - start
        return row, {"run": spec.run, "t": np.zeros(0), "nees": np.zeros((0, 2))}
    wall = time.perf_counter() - start
    for source, metrics in estimation_metrics(r).items():
        for key, v in metrics.items():
            row[f"{source}.{key}"] = v
    keep = r.t >= SETTLE_S
    tail = (1.0 - BAND_PROBABILITY) / 2.0
    for j, name in enumerate(("attitude", "position")):
        nees = r.nees[keep, j]
        nees = nees[np.isfinite(nees)]
        lo, hi = (_native.chi2_quantile(q, NEES_DOF[j]) for q in (tail, 1.0 - tail))
        row[f"{name}.anees"] = float(np.mean(nees)) if len(nees) else math.nan
        row[f"{name}.in_band"] = (
            float(np.mean((nees > lo) & (nees < hi))) if len(nees) else math.nan
        )
    row["resets"] = len(r.resets)
    row["rejections"] = int(sum(c["rejected"] for c in r.counters.values()))
    # Frames that kept the last good gain because a Riccati solve failed.
    row["riccati_fallbacks"] = r.riccati_fallbacks
    row.update(diverged=False, diverged_at_s=math.nan, error="", wall_time_s=wall)
    s = slice(None, None, NEES_STRIDE)
    return row, {"run": spec.run, "t": r.t[s], "nees": r.nees[s]}


def _empty_metrics() -> dict[str, float | int]:
    out: dict[str, float | int] = {}
    for source in ("filter", "dead_reckoning", "sensors"):
        for key in ("attitude_rms_deg", "position_rms_m", "velocity_rms_mps"):
            out[f"{source}.{key}"] = math.nan
    for name in ("attitude", "position"):
        out[f"{name}.anees"] = math.nan
        out[f"{name}.in_band"] = math.nan
    out["resets"] = 0
    out["rejections"] = 0
    out["riccati_fallbacks"] = 0
    return out


def run_batch(
    base: dict[str, Any], specs: Sequence[RunSpec]
) -> list[tuple[dict[str, Any], dict[str, Any]]]:
    """Runs in one task (a Dask task costs about a millisecond; a run tens of them), each
    sweep point's scenario built once."""
    root = Scenario.from_dict(base)
    scenarios: dict[int, Scenario] = {}
    out = []
    for s in specs:
        if s.point not in scenarios:
            scenarios[s.point] = point_scenario(root, dict(s.values))
        out.append(run_one(scenarios[s.point], s))
    return out


def auto_batch(runs: int, workers: int) -> int:
    """Runs per task: about 25 tasks per worker, between 1 and 64 runs each."""
    return max(1, min(64, math.ceil(runs / (25 * max(workers, 1)))))


def batches(runs: Sequence[RunSpec], size: int) -> Iterator[list[RunSpec]]:
    """``runs`` in consecutive groups of ``size``."""
    for i in range(0, len(runs), size):
        yield list(runs[i : i + size])


def run_campaign(
    spec: CampaignSpec | str | os.PathLike[str],
    out: str | os.PathLike[str],
    *,
    scheduler: str | None = None,
    serial: bool = False,
    workers: int | None = None,
    batch_size: int | None = None,
    progress: bool | Callable[[int, int], None] = False,
) -> Path:
    """Runs every run of ``spec`` not yet in the store at ``out`` and returns ``out``.

    Default: a Dask ``LocalCluster`` of ``workers`` processes (default: one per core), one
    thread each; ``scheduler`` the address of an existing cluster; ``serial`` in this
    process. Runs go in tasks of ``batch_size`` (default: about 25 tasks per worker, 1 to 64
    runs each: few enough files, and balanced to the end); each finished task's rows are
    written at once, so Ctrl-C (or a crash) keeps every finished run and a rerun skips them.
    ``progress``: a tqdm bar (True) or a callback ``(done, total)``."""
    from helistate.campaign_store import ResultStore

    campaign = spec if isinstance(spec, CampaignSpec) else CampaignSpec.from_toml(spec)
    store = ResultStore.open(out, campaign)
    done = store.finished_runs()
    todo = [r for r in campaign.runs() if r.run not in done]
    total = len(done) + len(todo)
    report = _progress(progress, total, len(done))
    base = campaign.base.to_dict()
    groups = list(batches(todo, batch_size or auto_batch(len(todo), _workers(serial, workers))))
    finished = execute(
        run_batch, [(base, g) for g in groups], serial=serial, scheduler=scheduler, workers=workers
    )
    # closing: an exception here (Ctrl-C included) shuts the cluster down at once, not when
    # the generator is collected.
    with contextlib.closing(finished):
        try:
            for results in finished:
                store.write(results)
                report(len(results))
        finally:
            report(-1)
    return Path(out)


def _workers(serial: bool, workers: int | None) -> int:
    return 1 if serial else workers or os.cpu_count() or 1


def execute(
    fn: Callable[..., Any],
    tasks: Sequence[tuple[Any, ...]],
    *,
    serial: bool = False,
    scheduler: str | None = None,
    workers: int | None = None,
) -> Generator[Any, None, None]:
    """``fn(*task)`` for every task, yielded as each finishes: in this process (``serial``),
    on the Dask scheduler at ``scheduler``, or on a ``LocalCluster`` of ``workers`` processes
    (default one per core) with one thread each, shut down when the generator is closed
    (use ``contextlib.closing`` so that an exception in the consumer closes it at once)."""
    if serial or not tasks:
        for task in tasks:
            yield fn(*task)
        return
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(
            n_workers=_workers(False, workers),
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
        )
    client = Client(scheduler or cluster)
    try:
        futures = [client.submit(fn, *task, pure=False) for task in tasks]
        for future in as_completed(futures):
            yield future.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _progress(
    progress: bool | Callable[[int, int], None], total: int, already: int
) -> Callable[[int], None]:
    """A callback taking the runs just finished (-1 when the campaign ends)."""
    if callable(progress):
        state = {"done": already}

        def call(n: int) -> None:
            if n > 0:
                state["done"] += n
                progress(state["done"], total)

        return call
    if not progress:
        return lambda _n: None
    from tqdm import tqdm

    bar = tqdm(total=total, initial=already, unit="run", desc="campaign", smoothing=0.1)

    def update(n: int) -> None:
        if n < 0:
            bar.close()
        else:
            bar.update(n)

    return update


def load_campaign(out: str | os.PathLike[str]) -> Any:
    """The results of a campaign as a pandas DataFrame, one row per run, sorted by run (the
    NEES series: :func:`load_nees`)."""
    from helistate.campaign_store import ResultStore

    return ResultStore(Path(out)).runs()


def load_nees(out: str | os.PathLike[str]) -> Any:
    """The stored NEES series: a DataFrame with columns run, t, attitude, position."""
    from helistate.campaign_store import ResultStore

    return ResultStore(Path(out)).nees()


__all__ = [
    "CampaignSpec",
    "RunSpec",
    "Sweep",
    "load_campaign",
    "load_nees",
    "point_scenario",
    "run_campaign",
]
