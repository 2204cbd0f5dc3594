"""`helistate paper`: outputs, metrics, reproducibility, atomic writes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from helistate._io import atomic_text
from helistate.cli import main
from helistate.montecarlo import run_monte_carlo
from helistate.scenario import Scenario


def run(out: Path, seed: int = 0) -> dict:  # type: ignore[type-arg]
    assert main(["paper", "--out", str(out), "--seed", str(seed)]) == 0
    return json.loads((out / "metrics.json").read_text())  # type: ignore[no-any-return]


def test_paper_writes_figures_and_metrics(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    m = run(tmp_path / "a")
    printed = capsys.readouterr().out
    for name in (
        "fig1_baseline.png",
        "fig2_quaternion.png",
        "fig3_position_velocity.png",
        "fig4_closed_loop.png",
        "metrics.json",
        "scenario.toml",
        "report.html",
    ):
        f = tmp_path / "a" / name
        assert f.stat().st_size > 500
        assert f"wrote {f}" in printed
    e = m["estimation"]
    for key in ("attitude_rms_deg", "position_rms_m", "velocity_rms_mps"):
        assert e["filter"][key] < e["dead_reckoning"][key]
        assert e["filter"][key] < e["sensors"][key]
    cl = m["closed_loop"]
    for key in ("theta_rms_deg", "phi_rms_deg"):
        assert cl["filter"][key] < cl["sensors"][key]
    assert set(m["consistency"]) == {"attitude_nees_mean_6dof", "position_nees_mean_6dof"}
    assert "[5/5] noisy sensors, filter feedback" in printed
    report = (tmp_path / "a" / "report.html").read_text()
    assert "theta_deg = 20.0" in report and "fig4_closed_loop.png" in report


def test_same_seed_same_metrics_different_seed_differs(tmp_path: Path) -> None:
    a, b, c = run(tmp_path / "a"), run(tmp_path / "b"), run(tmp_path / "c", seed=1)
    assert (tmp_path / "a" / "metrics.json").read_bytes() == (
        tmp_path / "b" / "metrics.json"
    ).read_bytes()
    assert a == b and a["estimation"] != c["estimation"]
    assert a["closed_loop"] != c["closed_loop"]


def test_interrupted_paper_leaves_no_half_written_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import helistate.plots

    def interrupt(*_args: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(helistate.plots, "closed_loop_figure", interrupt)
    assert main(["paper", "--out", str(tmp_path / "p")]) == 130
    assert "interrupted" in capsys.readouterr().err
    # The figures written before the interrupt were in the staging folder, which is gone: no
    # output folder at all, nothing hidden beside it (tests/test_staged_outputs.py has the
    # case of a folder with a previous run's outputs).
    assert list(tmp_path.iterdir()) == []


def test_simulate_command_writes_arrays_and_figures(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import numpy as np

    from helistate.scenario import Scenario

    sc = tmp_path / "s.toml"
    Scenario.paper("xcell").replace(duration=3.0).to_toml(sc)
    out = tmp_path / "sim"
    assert main(["simulate", str(sc), "--feedback", "sensors", "--out", str(out)]) == 0
    data = np.load(out / "simulation.npz")
    assert data["truth.quaternion"].shape == (301, 4)
    assert data["sensors.gps"].shape == (16, 3)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["feedback"] == "sensors"
    printed = capsys.readouterr().out
    for name in ("simulation.npz", "attitude_height_controls.png", "quaternion.png"):
        assert f"wrote {out / name}" in printed


def test_simulate_command_reports_divergence(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sc = tmp_path / "s.toml"
    sc.write_text("[sensors.imu]\ngyro_bias = [0.35, -0.35, 0.35]\n")
    out = str(tmp_path / "out")
    assert main(["simulate", str(sc), "--feedback", "dead_reckoning", "--out", out]) == 3
    assert "diverged at t = " in capsys.readouterr().err


def test_atomic_write_leaves_nothing_on_failure(tmp_path: Path) -> None:
    target = tmp_path / "x.json"
    with pytest.raises(RuntimeError), atomic_text(target) as f:
        f.write("partial")
        raise RuntimeError("interrupted")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_bad_arguments_give_a_clear_error(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["paper", "--seed", "x"])
    assert "invalid int value" in capsys.readouterr().err


def test_montecarlo_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "mc"
    args = ["montecarlo", "--vehicle", "xcell", "--runs", "4", "--duration", "3", "--out", str(out)]
    assert main(args) == 0
    m = json.loads((out / "montecarlo.json").read_text())
    assert m["runs"] == 4 and m["attitude"]["dof"] == 6
    # The file holds what the library computes for the same runs.
    sc = Scenario.paper("xcell").replace(duration=3.0)
    direct = run_monte_carlo(sc, runs=4).summary
    assert {k: m[k] for k in direct} == json.loads(json.dumps(direct))
    printed = capsys.readouterr().out
    for name in ("nees.png", "montecarlo.json", "scenario.toml", "report.html"):
        assert f"wrote {out / name}" in printed
    with pytest.raises(SystemExit) as e:
        main(["montecarlo", "--runs", "1", "--out", str(out)])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "--runs: 1: must be at least 2" in err and "runs of" not in err
