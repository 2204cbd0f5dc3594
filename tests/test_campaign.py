"""Campaigns: serial and Dask runs give the same rows, an interrupted campaign resumes to the
store an uninterrupted one writes, a diverging point is recorded and the campaign goes on,
and sweeps reach the runs (GPS noise raises the position RMS)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from helistate.campaign import CampaignSpec, Sweep, load_campaign, load_nees, run_campaign
from helistate.cli import main
from helistate.scenario import Scenario

#: Every column but the measured wall time is a pure function of the campaign.
WALL = "wall_time_s"


def spec(seeds: int = 5, **kw: object) -> CampaignSpec:
    base = Scenario.paper("xcell").replace(duration=3.0)
    sweeps = (Sweep("sensors.gps.sigma", (0.05, 0.5)),)
    return CampaignSpec(base=base, sweeps=kw.pop("sweeps", sweeps), seeds=seeds, entropy=11, **kw)  # type: ignore[arg-type]


def rows(out: Path) -> pd.DataFrame:
    return load_campaign(out).drop(columns=[WALL])


def test_serial_and_a_two_worker_cluster_give_identical_rows(tmp_path: Path) -> None:
    c = spec(seeds=10)  # 2 points × 10 seeds = 20 runs
    run_campaign(c, tmp_path / "serial", serial=True)
    run_campaign(c, tmp_path / "dask", workers=2, batch_size=3)
    a, b = rows(tmp_path / "serial"), rows(tmp_path / "dask")
    assert len(a) == 20 and a["run"].tolist() == list(range(20))
    pd.testing.assert_frame_equal(a, b, check_exact=True)
    pd.testing.assert_frame_equal(load_nees(tmp_path / "serial"), load_nees(tmp_path / "dask"))
    assert len(set(a["seed"])) == 20  # every run its own spawned seed


def test_an_existing_cluster_by_its_address(tmp_path: Path) -> None:
    from dask.distributed import LocalCluster

    c = spec(seeds=2)
    run_campaign(c, tmp_path / "serial", serial=True)
    with LocalCluster(n_workers=1, threads_per_worker=2, processes=False) as cluster:
        # Threads in one process: the native run releases the GIL.
        run_campaign(c, tmp_path / "remote", scheduler=cluster.scheduler_address)
    pd.testing.assert_frame_equal(rows(tmp_path / "serial"), rows(tmp_path / "remote"))


def test_an_interrupted_campaign_resumes_to_the_same_store(tmp_path: Path) -> None:
    c = spec(seeds=4)
    run_campaign(c, tmp_path / "whole", serial=True)

    def interrupt(done: int, _total: int) -> None:
        if done >= 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_campaign(c, tmp_path / "cut", serial=True, batch_size=1, progress=interrupt)
    cut = tmp_path / "cut"
    assert len(load_campaign(cut)) == 3
    assert not list(cut.rglob("*.tmp"))  # no half-written part
    # What a SIGKILL in the middle of a write leaves (no cleanup runs): removed on resume.
    (cut / "runs" / ".part-0000003-0000003.parquet.abc.tmp").write_bytes(b"half")
    seen: list[int] = []
    run_campaign(c, cut, serial=True, batch_size=4, progress=lambda done, _t: seen.append(done))
    assert seen[0] == 3 + 4 and seen[-1] == 8  # resumed after the 3 stored runs
    pd.testing.assert_frame_equal(rows(cut), rows(tmp_path / "whole"))
    assert load_campaign(cut)["run"].is_unique
    assert not list(cut.rglob("*.tmp"))


def test_a_store_of_another_campaign_is_refused(tmp_path: Path) -> None:
    run_campaign(spec(seeds=1), tmp_path / "s", serial=True)
    with pytest.raises(ValueError, match="holds another campaign"):
        run_campaign(spec(seeds=2), tmp_path / "s", serial=True)


def test_a_diverging_point_is_recorded_and_the_campaign_goes_on(tmp_path: Path) -> None:
    c = spec(
        seeds=2,
        sweeps=(Sweep("sensors.imu.gyro_bias", ((0.0, 0.0, 0.0), (0.35, -0.35, 0.35))),),
        feedback=("dead_reckoning",),
    )
    run_campaign(c, tmp_path / "d", serial=True)
    df = load_campaign(tmp_path / "d")
    ok, bad = df[df["point"] == 0], df[df["point"] == 1]
    assert not ok["diverged"].any() and np.isfinite(ok["filter.position_rms_m"]).all()
    assert bad["diverged"].all()
    # Measured: 2.350 s and 2.385 s (the tilt passes 85° once the gyro bias has integrated).
    assert ((bad["diverged_at_s"] > 1.5) & (bad["diverged_at_s"] < 3.0)).all()
    assert bad["error"].str.contains("lost the aircraft").all()
    assert (ok["riccati_fallbacks"] == 0).all()  # every frame's Riccati solve succeeded


def test_the_sweep_reaches_the_runs(tmp_path: Path) -> None:
    run_campaign(spec(seeds=3), tmp_path / "g", serial=True)
    df = load_campaign(tmp_path / "g")
    rms = df.groupby("value.sensors.gps.sigma")["filter.position_rms_m"].mean()
    # Measured: 0.082 m at σ 0.05 m, 9.8 m at σ 0.5 m (6.2–14.3 m over the seeds; the filter
    # still assumes 0.07 m), a ratio of 120.
    assert 0.04 < rms[0.05] < 0.16 and rms[0.5] > 60 * rms[0.05]


def test_a_campaign_sweeps_the_estimator_structure(tmp_path: Path) -> None:
    # Issue 14: the structure is a schema field like any other, so campaigns sweep it.
    c = spec(seeds=2, sweeps=(Sweep("estimator.structure", ("cascade", "coupled")),))
    run_campaign(c, tmp_path / "s", serial=True)
    df = load_campaign(tmp_path / "s")
    by = df.groupby("value.estimator.structure")
    assert set(by.groups) == {"cascade", "coupled"} and not df["diverged"].any()
    assert (by["filter.position_rms_m"].mean() < 0.2).all()
    a, b = (df[df["value.estimator.structure"] == s] for s in ("cascade", "coupled"))
    assert not np.allclose(a["position.anees"], b["position.anees"])


def test_campaign_file_errors_name_the_field(tmp_path: Path) -> None:
    f = tmp_path / "c.toml"
    f.write_text('[campaign]\nseeds = 2\n[[sweep]]\nfield = "sensors.gps.sigmaa"\nvalues = [1.0]\n')
    with pytest.raises(ValueError, match="sigmaa"):
        CampaignSpec.from_toml(f)
    f.write_text('[campaign]\nseeds = 2\n[[sweep]]\nfield = "sensors.gps.sigma"\nvalues = [-1.0]\n')
    with pytest.raises(ValueError, match="sigma"):
        CampaignSpec.from_toml(f)


def test_campaign_command_writes_store_and_report(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "c.toml"
    f.write_text(
        '[campaign]\nseeds = 2\nentropy = 3\n[scenario]\nvehicle = "xcell"\nduration = 2.0\n'
        '[[sweep]]\nfield = "estimator.gps_sigma"\ngrid = { start = 0.05, stop = 0.2, num = 2 }\n'
    )
    out = tmp_path / "out"
    assert main(["campaign", str(f), "--out", str(out), "--serial", "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "4 runs: 2 points × 1 feedback × 2 seeds" in printed
    for name in ("report.html", "sweep_estimator_gps_sigma.png", "nees_per_point.png"):
        assert f"wrote {out / name}" in printed
    assert len(load_campaign(out)) == 4


def test_montecarlo_runs_on_the_same_executor_with_the_same_result() -> None:
    from helistate.montecarlo import run_monte_carlo

    sc = Scenario.paper("xcell").replace(duration=2.0)
    serial = run_monte_carlo(sc, runs=6)
    dask = run_monte_carlo(sc, runs=6, serial=False, workers=2)
    assert np.array_equal(serial.anees, dask.anees) and np.array_equal(serial.t, dask.t)
    assert serial.summary == dask.summary
