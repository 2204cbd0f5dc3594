"""The paper's closed-loop experiment through the Python API: the comparisons the paper makes,
on the A109 and unchanged on the X-Cell, reproducibility, faults, and bad scenarios."""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

import helistate
from helistate import rotations
from helistate.montecarlo import MonteCarlo, run_monte_carlo
from helistate.paper import PaperRuns, run_paper, tracking_metrics
from helistate.scenario import AidingSpec, Faults, GpsSpec, Scenario


@pytest.fixture(scope="module")
def a109() -> PaperRuns:
    return run_paper(Scenario.paper("a109"), seed=0)


@pytest.fixture(scope="module")
def xcell() -> PaperRuns:
    return run_paper(Scenario.paper("xcell"), seed=0)


def check_paper_comparisons(x: PaperRuns) -> None:
    e = x.metrics["estimation"]
    for key in ("attitude_rms_deg", "position_rms_m", "velocity_rms_mps"):
        assert e["filter"][key] < e["dead_reckoning"][key], key
        assert e["filter"][key] < e["sensors"][key], key
    cl = x.metrics["closed_loop"]
    for key in ("theta_rms_deg", "phi_rms_deg"):
        assert cl["filter"][key] < cl["sensors"][key], key
        assert cl["filter"][key] < cl["dead_reckoning"][key], key
        # Sensor noise never reaches a controller fed the truth: it flies the baseline.
        assert cl["truth"][key] == 0.0
    assert all(n == 0 for n in x.metrics["riccati_fallbacks"].values())


def test_a109_paper_comparisons(a109: PaperRuns) -> None:
    check_paper_comparisons(a109)


def test_small_helicopter_same_estimator_same_comparisons(xcell: PaperRuns) -> None:
    # The estimator configuration is EstimatorConfig.paper() on both vehicles: model-free.
    assert xcell.scenario.estimator == Scenario.paper("a109").estimator
    check_paper_comparisons(xcell)


@pytest.mark.parametrize("vehicle", ["a109", "xcell"])
def test_baseline_tracks_the_commands(vehicle: str, a109: PaperRuns, xcell: PaperRuns) -> None:
    # Once the rate-limited command has arrived plus 3 s, the README's "within 0.005° and
    # 1 cm" (worst). Measured (A109 / X-Cell, worst): θ 0.0024° / 0.001°, φ 0.0031° / 0.002°,
    # ψ 0.0035° / 0.002°, h 6.0 mm / 3 mm.
    x = a109 if vehicle == "a109" else xcell
    tr = x.metrics["baseline_tracking"]
    for name in ("phi", "theta", "psi"):
        assert tr[f"{name}_max_deg"] < 0.005, (name, tr)
    assert tr["height_max_m"] < 0.01, tr
    # The advance ratio stays inside the rotor model's validity (NASA TP-1285's flapping forms
    # hold to μ ≈ 0.4).
    r = x.baseline
    speed = np.linalg.norm(r.truth.velocity, axis=1)
    tip = {"a109": 40.32 * 5.486, "xcell": 167.0 * 0.775}[vehicle]
    assert speed.max() / tip < 0.3


def assert_consistent(mc: MonteCarlo) -> None:
    """Both ANEES within 2 % + t(0.975, 99)·SE of 6 over 100 seeds, and at most 7 % of
    samples above the band (the bounds the test below derives)."""
    t_975_99 = 1.984217
    for name in ("attitude", "position"):
        m = mc.summary[name]
        allowed = 0.02 * 6 + t_975_99 * m["anees_standard_error"]
        assert abs(m["anees"] - 6.0) <= allowed, (name, m)
        assert m["fraction_above"] <= 0.07, (name, m)


def test_filter_consistency_in_closed_loop_monte_carlo() -> None:
    # 100 seeds of the paper run with filter feedback. One run's NEES is correlated over
    # seconds, so neither the per-sample χ² band of the seed average ([5.34, 6.70]) nor the
    # fraction of samples inside it (seeds 0–99: attitude 96.6 %, position 88.6 %; seeds
    # 100–199: 87 %, 88 %) is a sound test of the time average. The runs are independent: the
    # spread of the per-run time averages gives the ANEES's standard error, correlation
    # included, and a consistent filter's ANEES lies within t(0.975, 99)·SE of 6. Measured
    # (seeds 0–99): attitude 6.226 ± 0.241, position 5.981 ± 0.090; seeds 100–199: 5.822 ±
    # 0.217, 5.927 ± 0.102. A 2 % model tolerance is allowed on top, as in the Rust
    # consistency tests (the attitude filter is measured 1.7 % over-confident over 250
    # open-loop seeds). Over-confidence, the dangerous side, is also bounded per sample: the
    # seed average is above the band at 3.4 % (attitude) and 1.4 % (position) of samples;
    # bound 7 % (2× the larger).
    mc = run_monte_carlo(Scenario.paper("a109"), runs=100)
    assert_consistent(mc)
    for name in ("attitude", "position"):
        m = mc.summary[name]
        # The summary's standard error is that of the per-run averages it returns.
        se = np.std(mc.run_anees[:, 0 if name == "attitude" else 1], ddof=1) / 10.0
        assert m["anees_standard_error"] == pytest.approx(se, rel=1e-12)


@pytest.mark.parametrize("delayed", [False, True], ids=["paper", "gps_latency_0.2s"])
def test_coupled_filter_consistency_in_closed_loop_monte_carlo(delayed: bool) -> None:
    # The same 100 seeds and bounds with the coupled 15-state filter feeding the controller
    # (issue 14), on the paper's run and with 0.2 s of GPS latency told to the filter
    # (scenarios/gps_latency_compensated.toml: fused at the time of validity through the
    # same Navigator). Measured (seeds 0–99): paper attitude 6.266 ± 0.231, position
    # 5.824 ± 0.086 (cascade: 6.226 ± 0.241, 5.981 ± 0.090), above the band at 4.6 % and
    # 1.1 % of samples; with the latency 6.208 ± 0.228, 5.792 ± 0.088 (cascade 6.213 ±
    # 0.241, 5.950 ± 0.092).
    root = Path(__file__).parents[1]
    sc = (
        Scenario.from_toml(root / "scenarios" / "gps_latency_compensated.toml")
        if delayed
        else Scenario.paper("a109")
    )
    sc = sc.replace(estimator=dataclasses.replace(sc.estimator, structure="coupled"))
    assert_consistent(run_monte_carlo(sc, runs=100))


def test_same_seed_same_run_different_seed_differs() -> None:
    sc = Scenario.paper("xcell").replace(duration=4.0)
    a, b, c = (helistate.simulate(sc, "filter", s) for s in (7, 7, 8))
    assert np.array_equal(a.truth.quaternion, b.truth.quaternion)
    assert np.array_equal(a.estimate.position, b.estimate.position, equal_nan=True)
    assert not np.array_equal(a.estimate.position, c.estimate.position)


def test_sim_result_shapes_and_sensor_log(a109: PaperRuns) -> None:
    r = a109.runs["filter"]
    n = len(r.t)
    assert r.truth.quaternion.shape == (n, 4) and r.controls.shape == (n, 4)
    assert r.estimate.valid.all() and np.isfinite(r.estimate.quaternion).all()
    log = r.sensors
    assert len(log.gyro[0]) == n and len(log.gps[0]) == int(15.0 * 5) + 1
    # The log replays through the same estimator to the same answer as the closed loop saw.
    est = helistate.estimate(log, r.scenario.estimator)
    k = np.searchsorted(r.t, est.t)
    assert np.allclose(est.quaternion, r.estimate.quaternion[k], atol=1e-9)


@pytest.mark.parametrize("structure", ["cascade", "coupled"])
def test_gps_dropout_and_outliers_are_survived(structure: str) -> None:
    base = Scenario.paper("xcell")
    base = base.replace(estimator=dataclasses.replace(base.estimator, structure=structure))
    faulty = base.replace(
        sensors=dataclasses.replace(
            base.sensors,
            gps=GpsSpec(faults=Faults(dropouts=((3.0, 6.0),))),
            compass=AidingSpec(faults=Faults(outlier_probability=0.05, outlier_sigmas=50.0)),
        )
    )
    clean = helistate.simulate(base, "filter", 3)
    r = helistate.simulate(faulty, "filter", 3)
    gt = r.sensors.gps[0]
    assert not np.any((gt >= 3.0) & (gt < 6.0))

    # The χ² gate rejects the 50σ compass outliers, so attitude stays as good as without them.
    def att_rms(x: helistate.SimResult) -> float:
        e = rotations.attitude_error(x.truth.quaternion, x.estimate.quaternion)
        return float(np.degrees(np.sqrt(np.mean(np.sum(e * e, axis=1)))))

    assert att_rms(r) < 1.5 * att_rms(clean)
    # During the outage the position error grows, and the filter's σ grows with it.
    k = (r.t > 3.0) & (r.t < 6.0)
    assert r.sigma[k, 3].max() > 3 * clean.sigma[k, 3].max()


@pytest.mark.parametrize("feedback", ["filter", "dead_reckoning", "sensors"])
def test_a_sensor_silent_for_the_whole_run_is_refused_before_it_starts(feedback: str) -> None:
    # The compass in dropout throughout, in two windows that together cover the run: the
    # filter never starts, and the run used to "succeed" with every estimate NaN while the
    # aircraft flew on its trim controls. Now an error naming the field, before running.
    base = Scenario.paper("xcell")
    silent = base.replace(
        sensors=dataclasses.replace(
            base.sensors,
            compass=AidingSpec(faults=Faults(dropouts=((4.0, 100.0), (0.0, 4.5)))),
        )
    )
    with pytest.raises(ValueError, match=r"sensors\.compass\.faults\.dropouts: the dropouts cover"):
        helistate.simulate(silent, feedback, 0)
    # The truth needs no sensor; a gap in the cover leaves the filter a chance to start.
    assert np.isfinite(helistate.simulate(silent, "truth", 0).truth.position).all()
    gap = base.replace(
        sensors=dataclasses.replace(
            base.sensors,
            compass=AidingSpec(faults=Faults(dropouts=((0.0, 4.0), (4.5, 100.0)))),
        )
    )
    r = helistate.simulate(gap, "filter", 0)
    assert r.estimate.valid.any()


def test_divergence_is_a_clear_error() -> None:
    # Dead reckoning with a 20 °/s gyro bias loses the aircraft; the error names the time.
    sc = Scenario.paper("a109")
    d = math.radians(20.0)
    bad = sc.replace(
        sensors=dataclasses.replace(
            sc.sensors, imu=dataclasses.replace(sc.sensors.imu, gyro_bias=(d, -d, d))
        )
    )
    with pytest.raises(helistate.SimulationError, match=r"at t = \d+\.\d+ s"):
        helistate.simulate(bad, "dead_reckoning", 0)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "durration = 3.0\n",
            r"durration: unknown field `durration`, expected one of .*`duration`",
        ),
        ("[command]\ntheta_deg = 45.0\n", r"command\.theta_deg: value 45 is out of range"),
        ("[sensors.gps]\nsigma = -1.0\n", r"sensors\.gps\.sigma.*out of range"),
        ("[sensors.gps]\nrate = 7.0\n", r"sensors\.gps\.rate.*whole fraction"),
        ("[sensors.imu]\nrate = 0.0\n", r"sensors\.imu\.rate.*positive"),
        ("[sensors.compass]\nrate = 150.0\n", r"sensors\.compass\.rate"),
        ("[sensors.gps.faults]\ndropouts = [[5.0, 4.0]]\n", r"sensors\.gps\.faults\.dropouts\[0\]"),
        ("[sensors.gps]\ndropouts = [[1.0, 2.0]]\n", r"sensors\.gps\.dropouts: unknown field"),
        ("[sensors.gps.faults]\ndropouts = [[1.0]]\n", r"sensors\.gps\.faults\.dropouts\[0\]"),
        ('duration = "long"\n', r"duration: invalid type: string"),
        (
            "[sensors.imu]\ngyro_rate_noise_density = -0.1\n",
            r"gyro_rate_noise_density.*out of range",
        ),
        ("[sensors]\nlidar = {}\n", r"sensors\.lidar: unknown field"),
        ('vehicle = "blimp"\n', "vehicle"),
        ("[estimator]\ngps_sigma = 0.0\n", "gps_sigma"),
        ('[controller]\nfactorisation = "exact"\n', r"controller\.factorisation"),
        ("[controller]\nmax_rate = 0.0\n", r"controller\.max_rate.*out of range"),
        ("[controller]\nq_weight = 1.0\n", r"controller\.q_weight: unknown field"),
        ("[estimator]\ngps_noise = 1.0\n", r"estimator\.gps_noise: unknown field"),
        ("[command]\ntheta = 0.3\n", r"command\.theta: unknown field .*`theta_deg`"),
    ],
)
def test_bad_scenarios_are_clear_errors(tmp_path: Path, text: str, message: str) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(ValueError, match=message):
        Scenario.from_toml(p)


def test_scenario_toml_round_trip(tmp_path: Path) -> None:
    sc = Scenario.paper("xcell").replace(
        sensors=dataclasses.replace(
            Scenario.paper().sensors, gps=GpsSpec(rate=10.0, faults=Faults(dropouts=((1.0, 2.0),)))
        )
    )
    p = tmp_path / "s.toml"
    sc.to_toml(p)
    assert Scenario.from_toml(p) == sc


def test_secant_factorisation_from_a_scenario_file(tmp_path: Path) -> None:
    p = tmp_path / "s.toml"
    p.write_text('vehicle = "xcell"\nduration = 6.0\n[controller]\nfactorisation = "secant"\n')
    sc = Scenario.from_toml(p)
    assert sc.controller.factorisation == "secant"
    r = helistate.simulate(sc, "filter", 0)
    frozen = helistate.simulate(sc.replace(controller=Scenario().controller), "filter", 0)
    assert r.riccati_fallbacks == 0
    # A different controller, the same physics: close but not identical trajectories.
    d = np.abs(r.truth.euler - frozen.truth.euler).max()
    assert 0.0 < d < np.radians(1.0)


def test_bad_feedback_and_seed() -> None:
    with pytest.raises(ValueError, match="feedback"):
        helistate.simulate(Scenario.paper(), "gps", 0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="seed"):
        helistate.simulate(Scenario.paper(), "filter", -1)


def test_vehicle_parameter_file_beside_the_scenario(tmp_path: Path) -> None:
    repo = Path(__file__).resolve().parents[1]
    params = (repo / "crates/helistate-sim/data/xcell.toml").read_text()
    (tmp_path / "heli.toml").write_text(params.replace('name = "', 'name = "copy of '))
    (tmp_path / "s.toml").write_text('vehicle = "heli.toml"\nduration = 2.0\n')
    sc = Scenario.from_toml(tmp_path / "s.toml")
    assert Path(sc.vehicle) == tmp_path / "heli.toml"
    r = helistate.simulate(sc, "filter", 0)
    same = helistate.simulate(Scenario(vehicle="xcell", duration=2.0), "filter", 0)
    assert np.array_equal(r.truth.position, same.truth.position)
    (tmp_path / "bad.toml").write_text(params.replace("mass = 8.2", "mass = -8.2"))
    (tmp_path / "s2.toml").write_text('vehicle = "bad.toml"\n')
    with pytest.raises(ValueError, match=r"vehicle.*mass"):
        Scenario.from_toml(tmp_path / "s2.toml")


def test_unmodelled_gps_latency_degrades_the_filter() -> None:
    # 0.4 s of GPS latency the filter does not know about, at the manoeuvre's 10–30 m/s: the
    # fixes disagree with the prediction by metres. Measured: position RMS 0.083 m → 23 m,
    # mean NEES 6.5 → 5500 (the 99.99 % gate then refuses most fixes, so it never recovers).
    sc = Scenario.paper("a109")
    late = sc.replace(
        sensors=dataclasses.replace(
            sc.sensors, gps=dataclasses.replace(sc.sensors.gps, latency=0.4)
        )
    )
    a, b = helistate.simulate(sc, "filter", 0), helistate.simulate(late, "filter", 0)

    def pos_rms(r: helistate.SimResult) -> float:
        e = r.truth.position - r.estimate.position
        return float(np.sqrt(np.mean(np.sum(e * e, axis=1))))

    assert pos_rms(b) > 3 * pos_rms(a)
    assert np.nanmean(b.nees[:, 1]) > 3 * np.nanmean(a.nees[:, 1])
    with pytest.raises(ValueError, match=r"sensors\.gps\.latency.*whole number"):
        sc.replace(
            sensors=dataclasses.replace(
                sc.sensors, gps=dataclasses.replace(sc.sensors.gps, latency=0.015)
            )
        )


GOLDEN = Path(__file__).parent / "golden" / "paper_metrics.json"


def _leaves(d: object, prefix: str = "") -> dict[str, object]:
    if isinstance(d, dict):
        out: dict[str, object] = {}
        for k, v in d.items():
            out.update(_leaves(v, f"{prefix}{k}."))
        return out
    return {prefix.rstrip("."): d}


def test_paper_metrics_match_the_golden_file(a109: PaperRuns) -> None:
    # tests/golden/paper_metrics.json is `helistate paper`'s metrics.json (seed 0), changed
    # only deliberately, in the commit that explains why. The same build reproduces it byte
    # for byte; the tolerance, 1e-9 relative (1e-12 absolute for exact zeros), absorbs libm
    # and instruction-selection differences between machines, nothing more.
    golden = json.loads(GOLDEN.read_text())
    golden.pop("version")
    ours, want = _leaves(a109.metrics), _leaves(golden)
    assert ours.keys() == want.keys()
    for key, value in want.items():
        if isinstance(value, float):
            assert ours[key] == pytest.approx(value, rel=1e-9, abs=1e-12), key
        else:
            assert ours[key] == value, key


def test_readme_paper_figures(a109: PaperRuns) -> None:
    # The README's "Paper run, seed 0" figures, to the digits it quotes.
    e, cl = a109.metrics["estimation"], a109.metrics["closed_loop"]
    quoted = {
        ("filter", "attitude_rms_deg"): (0.30, 2),
        ("sensors", "attitude_rms_deg"): (1.08, 2),
        ("dead_reckoning", "attitude_rms_deg"): (5.6, 1),
        ("filter", "position_rms_m"): (0.083, 3),
        ("sensors", "position_rms_m"): (3.3, 1),
        ("dead_reckoning", "position_rms_m"): (27.0, 0),
        ("filter", "velocity_rms_mps"): (0.15, 2),
        ("sensors", "velocity_rms_mps"): (1.17, 2),
        ("dead_reckoning", "velocity_rms_mps"): (6.0, 1),
    }
    for (source, key), (value, digits) in quoted.items():
        assert round(e[source][key], digits) == value, (source, key, e[source][key])
    for source, (theta, phi) in {
        "filter": (0.25, 0.16),
        "sensors": (0.44, 0.66),
        "dead_reckoning": (0.80, 5.9),
    }.items():
        assert round(cl[source]["theta_rms_deg"], 2) == theta, source
        assert round(cl[source]["phi_rms_deg"], 1 if phi > 1 else 2) == phi, source


def _as_lists(v: object) -> object:
    if isinstance(v, dict):
        return {k: _as_lists(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_as_lists(x) for x in v]
    return v


@pytest.mark.parametrize("vehicle", ["a109", "xcell"])
def test_scenario_classes_are_the_native_schema(vehicle: str) -> None:
    # Every dataclass of helistate.scenario mirrors ScenarioFile: same keys, same order, same
    # defaults, at every level.
    from helistate import _native

    native = _native.paper_scenario(vehicle)
    ours = Scenario.paper(vehicle).to_dict()

    def keys(d: object) -> object:
        return {k: keys(v) for k, v in d.items()} if isinstance(d, dict) else None

    assert keys(ours) == keys(native)
    assert _as_lists(ours) == _as_lists(native)
    assert list(ours) == list(native)
    if vehicle == "a109":
        defaults = _as_lists(_native.scenario_defaults(vehicle))
        assert _as_lists(Scenario().to_dict()) == defaults
        # The defaults are the paper's but for physical inclinometers, which the estimator
        # is told of; the paper's own experiment keeps the ideal ones.
        expected = copy.deepcopy(_as_lists(native))
        expected["sensors"]["inclinometer"].update(model="specific_force", lag=0.05)
        expected["estimator"].update(inclinometer_model="specific_force", inclinometer_lag=0.05)
        assert defaults == expected
        assert native["sensors"]["inclinometer"]["model"] == "gravity"


def test_sim_result_reports_the_fusion_horizon_and_resets() -> None:
    sc = Scenario.paper("xcell").replace(duration=4.0)
    late = sc.replace(
        sensors=dataclasses.replace(
            sc.sensors, gps=dataclasses.replace(sc.sensors.gps, latency=0.2)
        ),
        estimator=dataclasses.replace(sc.estimator, gps_delay=0.2),
    )
    r = helistate.simulate(late, "filter", 1)
    assert r.fusion_error.shape == (len(r.t), 2)
    assert np.nanmax(r.fusion_error[:, 1]) < 1.0
    assert len(r.resets) == 0 and r.counters["gps"]["accepted"] >= 18
    assert r.health == {
        "forced_releases": 0,
        "events_lost": 0,
        "resets": 0,
        "imu_gaps": 0,
        "uncompensated_tilt": 0,
    }


def test_figures_say_the_covariance_is_the_fusion_horizons() -> None:
    from helistate.paper import estimation_view

    sc = Scenario.paper("xcell").replace(duration=2.0)
    assert estimation_view(helistate.simulate(sc, "filter", 0)).sigma_label == "filter 3σ"
    late = sc.replace(estimator=dataclasses.replace(sc.estimator, gps_delay=0.2))
    label = estimation_view(helistate.simulate(late, "filter", 0)).sigma_label
    assert label == "filter 3σ (fusion horizon, 0.2 s earlier)"


@pytest.mark.parametrize(
    ("feedback", "noise_free", "measured"), [("truth", True, 9.8e-5), ("filter", False, 3.6e-4)]
)
def test_held_gain_and_loose_riccati_tolerance_track_as_solving_every_frame(
    feedback: str, noise_free: bool, measured: float
) -> None:
    # The default controller solves its Riccati equation every third frame to a relative
    # residual of 1e-4 (half the cost of a run); against solving every frame to 1e-9 the
    # aircraft's attitude differs by at most `measured` degrees once the command has arrived
    # (0.018° during the transient), and every tracking maximum moves by under 1e-4°.
    sc = Scenario.paper()
    every_frame = sc.replace(
        controller=dataclasses.replace(sc.controller, gain_period=1, riccati_tolerance=1e-9)
    )
    fast = helistate.simulate(sc, feedback, 0, noise_free=noise_free)  # type: ignore[arg-type]
    ref = helistate.simulate(every_frame, feedback, 0, noise_free=noise_free)  # type: ignore[arg-type]
    m_fast, m_ref = tracking_metrics(fast), tracking_metrics(ref)
    after = fast.t >= m_fast["window_start_s"]
    d = np.degrees(np.abs(rotations.wrap(fast.truth.euler - ref.truth.euler)))
    assert d[after].max() < 2 * measured
    for key in ("phi_max_deg", "theta_max_deg", "psi_max_deg"):
        assert abs(m_fast[key] - m_ref[key]) < 2e-4, key


def test_rotor_vibration_and_clipping_reach_the_sensor_log() -> None:
    # X-Cell, 40 m/s² of main-rotor 1/rev on the accelerometer's z over gravity, a ±8 g
    # range: the peaks clip (about half the samples at this amplitude), each flagged on its
    # axis and only there, and the clipped reading is the range itself (issue 12; the
    # spectrum and aliasing are crates/helistate-sim/tests/vibration.rs).
    from helistate.scenario import VibrationSpec

    base = Scenario.paper("xcell").replace(duration=3.0)
    imu = dataclasses.replace(
        base.sensors.imu,
        accel_range=8 * 9.80665,
        vibration=VibrationSpec(accel_main_1p=(0.0, 0.0, 80.0)),
    )
    r = helistate.simulate(
        base.replace(sensors=dataclasses.replace(base.sensors, imu=imu)), "truth", 0
    )
    _, accel = r.sensors.accel
    flagged = r.imu_clipped[:, 2]
    assert 0.05 < flagged.mean() < 0.5
    np.testing.assert_array_equal(np.abs(accel[flagged, 2]), 8 * 9.80665)
    assert np.all(np.abs(accel[~flagged, 2]) < 8 * 9.80665)
    assert not r.imu_clipped[:, [0, 1, 3, 4, 5]].any()
    # Without vibration nothing clips and the run is the paper's.
    clean = helistate.simulate(base, "truth", 0)
    assert not clean.imu_clipped.any()


def _vibrating(base: Scenario, z_1p: float, z_tail: float = 0.0) -> Scenario:
    from helistate.scenario import VibrationSpec

    imu = dataclasses.replace(
        base.sensors.imu,
        accel_range=8 * 9.80665,
        vibration=VibrationSpec(accel_main_1p=(0.0, 0.0, z_1p), accel_tail_1p=(0.0, 0.0, z_tail)),
    )
    return base.replace(sensors=dataclasses.replace(base.sensors, imu=imu))


def test_clip_flags_keep_the_filter_honest_and_the_aircraft_flying() -> None:
    # Part of issue 12, the clip flags alone (adaptive noise off; tests/test_vibration.py has
    # both): the X-Cell with vertical vibration at main-rotor 1/rev and tail-rotor 1/rev
    # (aliased to 23.9 Hz) on a ±8 g accelerometer. The filter inflates a clipped axis's noise
    # (0.5 g per sample, PX4 EKF2's) on the NED axes it maps to. Measured over seeds 0–5:
    # - 60 + 20 m/s²: position NEES 35.7–41.9 ignoring the flags, 14.7–18.2 with them (still
    #   above 6: the jitter of the unclipped vibration is what adaptive noise adds), RMS
    #   0.097–0.112 m either way;
    # - 80 m/s²: ignoring the flags every seed loses the aircraft (7.0–8.7 s), with them every
    #   seed flies the manoeuvre (NEES 22.2–28.4, RMS 0.17–0.21 m).
    base = Scenario.paper("xcell")
    ignored = dataclasses.replace(base.estimator, clipped_accel_sigma=0.0)
    moderate = _vibrating(base, 60.0, 20.0)
    for seed in (0, 1):
        handled = helistate.simulate(moderate, "filter", seed)
        blind = helistate.simulate(moderate.replace(estimator=ignored), "filter", seed)
        k = handled.t > 3.0
        nees_handled = float(np.mean(handled.nees[k, 1]))
        nees_blind = float(np.mean(blind.nees[k, 1]))
        assert nees_handled < 0.5 * nees_blind, (nees_handled, nees_blind)
        rms = [
            float(np.sqrt(np.mean(np.sum((x.estimate.position - x.truth.position) ** 2, 1))))
            for x in (handled, blind)
        ]
        assert rms[0] <= 1.02 * rms[1], rms
    strong = _vibrating(base, 80.0)
    flown = helistate.simulate(strong, "filter", 0)
    assert flown.imu_clipped[:, 2].mean() > 0.1  # measured 0.17
    assert np.isfinite(flown.estimate.position).all()
    with pytest.raises(helistate.SimulationError, match=r"at t = [78]\."):
        helistate.simulate(strong.replace(estimator=ignored), "filter", 0)
