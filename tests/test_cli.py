"""`helistate paper`: outputs, metrics, reproducibility, atomic writes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from helistate._io import atomic_text
from helistate.cli import main


def run(out: Path, seed: int = 0) -> dict:  # type: ignore[type-arg]
    assert main(["paper", "--out", str(out), "--duration", "30", "--seed", str(seed)]) == 0
    return json.loads((out / "metrics.json").read_text())  # type: ignore[no-any-return]


def test_paper_writes_figures_and_metrics(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    m = run(tmp_path / "a")
    printed = capsys.readouterr().out
    for name in (
        "fig2_quaternion.png",
        "fig3_position_velocity.png",
        "metrics.json",
        "report.html",
    ):
        f = tmp_path / "a" / name
        assert f.stat().st_size > 500
        assert f"wrote {f}" in printed
    e = m["estimation"]
    for key in ("attitude_rms_deg", "position_rms_m", "velocity_rms_mps"):
        assert e["filter"][key] < e["dead_reckoning"][key]
        assert e["filter"][key] < e["sensors"][key]
    c = m["consistency"]
    assert 4.0 < c["attitude_nees_mean_6dof"] < 8.0
    assert 4.0 < c["position_nees_mean_6dof"] < 8.0


def test_same_seed_same_metrics_different_seed_differs(tmp_path: Path) -> None:
    a, b, c = run(tmp_path / "a"), run(tmp_path / "b"), run(tmp_path / "c", seed=1)
    assert (tmp_path / "a" / "metrics.json").read_bytes() == (
        tmp_path / "b" / "metrics.json"
    ).read_bytes()
    assert a == b and a["estimation"] != c["estimation"]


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
