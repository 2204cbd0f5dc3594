"""The paper's experiments end to end: the noise-free baseline, then the noisy closed loop with
each state source, scored against the truth and the baseline."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from helistate import rotations
from helistate._arrays import rms_norm
from helistate.scenario import Scenario
from helistate.simulate import FEEDBACKS, SimResult, simulate

if TYPE_CHECKING:
    from helistate.plots import EstimationView

_DEG = float(np.degrees(1.0))


@dataclass(frozen=True)
class PaperRuns:
    """The baseline (truth feedback, no noise) and one noisy run per state source."""

    scenario: Scenario
    seed: int
    baseline: SimResult
    runs: dict[str, SimResult]
    metrics: dict[str, Any]


def estimation_metrics(r: SimResult) -> dict[str, dict[str, float]]:
    """RMS errors against the truth of the filters, dead reckoning and the raw sensors (over
    the rows where each has a value): attitude as the rotation angle of the error [deg]."""
    out: dict[str, dict[str, float]] = {}
    for name, track in (
        ("filter", r.estimate),
        ("dead_reckoning", r.dead_reckoning),
        ("sensors", r.measured),
    ):
        k = track.valid
        att = rotations.attitude_error(r.truth.quaternion[k], track.quaternion[k])
        out[name] = {
            "attitude_rms_deg": rms_norm(att) * _DEG,
            "position_rms_m": rms_norm(r.truth.position[k] - track.position[k]),
            "velocity_rms_mps": rms_norm(r.truth.velocity[k] - track.velocity[k]),
        }
    return out


def deviation_from(baseline: SimResult, r: SimResult) -> dict[str, float]:
    """RMS deviation of θ and φ from the noise-free baseline [deg]."""
    n = min(len(baseline.t), len(r.t))
    d = rotations.wrap(r.truth.euler[:n] - baseline.truth.euler[:n])
    return {
        "theta_rms_deg": float(np.sqrt(np.mean(d[:, 1] ** 2))) * _DEG,
        "phi_rms_deg": float(np.sqrt(np.mean(d[:, 0] ** 2))) * _DEG,
    }


def tracking_metrics(r: SimResult, settle: float = 3.0) -> dict[str, float]:
    """How the run tracks its final command once the rate-limited command has arrived plus
    ``settle`` seconds: RMS and worst error of φ, θ, ψ [deg] and h [m]."""
    c = r.scenario.command
    angles = np.array([c.phi_deg, c.theta_deg, c.psi_deg])
    arrive = c.start + float(np.max(np.abs(angles))) / c.rate_limit_deg_s + settle
    k = r.t >= arrive
    if not np.any(k):
        return {"window_start_s": arrive}
    e = rotations.wrap(r.truth.euler[k] - np.radians(angles)) * _DEG
    h = -r.truth.position[k, 2] - c.height
    out: dict[str, float] = {"window_start_s": float(arrive)}
    for i, name in enumerate(("phi", "theta", "psi")):
        out[f"{name}_rms_deg"] = float(np.sqrt(np.mean(e[:, i] ** 2)))
        out[f"{name}_max_deg"] = float(np.max(np.abs(e[:, i])))
    out["height_rms_m"] = float(np.sqrt(np.mean(h**2)))
    out["height_max_m"] = float(np.max(np.abs(h)))
    return out


def run_paper(
    scenario: Scenario | None = None,
    seed: int = 0,
    progress: Callable[[str], None] | None = None,
) -> PaperRuns:
    """Runs the baseline and the four state sources and scores them. ``progress`` receives a
    line per run."""
    sc = scenario if scenario is not None else Scenario.paper()
    say = progress or (lambda _line: None)
    total = 1 + len(FEEDBACKS)
    say(f"[1/{total}] baseline: truth feedback, no noise ({sc.duration:g} s, {sc.vehicle})")
    baseline = simulate(sc, "truth", seed, noise_free=True)
    runs: dict[str, SimResult] = {}
    for i, fb in enumerate(FEEDBACKS, start=2):
        say(f"[{i}/{total}] noisy sensors, {fb} feedback")
        runs[fb] = simulate(sc, fb, seed)
    f = runs["filter"]
    nees = f.nees
    metrics: dict[str, Any] = {
        "seed": seed,
        "vehicle": sc.vehicle,
        "duration_s": sc.duration,
        "estimation": estimation_metrics(f),
        "closed_loop": {fb: deviation_from(baseline, r) for fb, r in runs.items()},
        "baseline_tracking": tracking_metrics(baseline),
        "consistency": {
            "attitude_nees_mean_6dof": float(np.nanmean(nees[:, 0])),
            "position_nees_mean_6dof": float(np.nanmean(nees[:, 1])),
        },
        "riccati_fallbacks": {
            fb: r.riccati_fallbacks for fb, r in {"baseline": baseline, **runs}.items()
        },
        "control_frames": baseline.control_frames,
    }
    return PaperRuns(sc, seed, baseline, runs, metrics)


def estimation_view(r: SimResult) -> EstimationView:
    """Figs. 2 and 3 from a closed-loop run (the filter estimates the whole run)."""
    # matplotlib loads with the figures, not with the metrics (campaign workers need only
    # those).
    from helistate.plots import EstimationView

    k = r.estimate.valid & r.dead_reckoning.valid
    log = r.sensors
    it = log.inclinometer[0]
    j = np.clip(np.searchsorted(log.compass[0], it, side="right") - 1, 0, None)
    sensor_q = rotations.from_euler(np.column_stack([log.inclinometer[1], log.compass[1][j]]))
    gt, gps = log.gps
    kg = np.searchsorted(r.t, gt)
    vt = gt[1:]
    vg = np.diff(gps, axis=0) / np.diff(gt)[:, None]
    kv = np.searchsorted(r.t, vt)
    return EstimationView(
        t=r.t[k],
        truth_quaternion=r.truth.quaternion[k],
        filter_quaternion=r.estimate.quaternion[k],
        dead_reckoning_quaternion=r.dead_reckoning.quaternion[k],
        sensor_t=it,
        sensor_quaternion=sensor_q,
        attitude_sigma=r.sigma[k, 0:3],
        truth_position=r.truth.position[k],
        truth_velocity=r.truth.velocity[k],
        filter_position=r.estimate.position[k],
        filter_velocity=r.estimate.velocity[k],
        dead_reckoning_position=r.dead_reckoning.position[k],
        dead_reckoning_velocity=r.dead_reckoning.velocity[k],
        position_sigma=r.sigma[k, 3:6],
        velocity_sigma=r.sigma[k, 6:9],
        gps_t=gt,
        gps_error=r.truth.position[kg] - gps,
        gps_velocity_t=vt,
        gps_velocity_error=r.truth.velocity[kv] - vg,
        sigma_label=_sigma_label(r),
    )


def _sigma_label(r: SimResult) -> str:
    e = r.scenario.estimator
    lag = max(e.gps_delay, e.gps_velocity_delay, e.compass_delay, e.inclinometer_delay)
    return "filter 3σ" if lag == 0 else f"filter 3σ (fusion horizon, {lag:g} s earlier)"
