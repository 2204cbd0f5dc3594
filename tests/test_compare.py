"""`helistate compare` (issue 14): the cascade against the coupled 15-state filter on the
closed-loop cases and the real logs; its outputs and what they must show."""

from __future__ import annotations

import json

import pytest
from shared_data import shared_data

from helistate.cli import main
from helistate.compare import LOGS, cases, run_log

DATA = shared_data()


@pytest.fixture(scope="module")
def study(tmp_path_factory: pytest.TempPathFactory) -> dict:  # type: ignore[type-arg]
    out = tmp_path_factory.mktemp("compare") / "out"
    assert main(["compare", "--out", str(out), "--runs", "4", "--data", str(DATA)]) == 0
    for name in ("compare.json", "compare.md", "compare.png", "report.html"):
        assert (out / name).stat().st_size > 500, name
    md = (out / "compare.md").read_text()
    assert "| accel_bias | coupled |" in md and "| sample" not in md
    return json.loads((out / "compare.json").read_text())  # type: ignore[no-any-return]


def test_every_case_and_log_is_scored_by_both_structures(study: dict) -> None:  # type: ignore[type-arg]
    assert set(study["cases"]) == {c.name for c in cases()}
    for case in study["cases"].values():
        for s in ("cascade", "coupled"):
            assert case[s]["lost"] == 0, case
            assert 3.0 < case[s]["position_anees"] < 10.0, case
    assert set(study["logs"]) == set(LOGS) and not study["skipped_logs"]
    ns = study["ns_per_imu_sample"]
    assert ns["cascade"] > 0 and ns["coupled"] > 0


def test_an_accelerometer_bias_is_what_the_coupled_filter_is_for(study: dict) -> None:  # type: ignore[type-arg]
    # 4 seeds, true bias 0.2 m/s² on x (20 seeds measured: cascade position ANEES 8.19 ± 0.20
    # and 0.095 m RMS, coupled 6.50 ± 0.17, 0.089 m, bias 0.192). The cascade, which has no
    # bias state, is over-confident and less accurate; the coupled filter finds the bias.
    c = study["cases"]["accel_bias"]
    assert c["cascade"]["position_anees"] > c["coupled"]["position_anees"] + 1.0
    assert c["coupled"]["position_rms_m"] < c["cascade"]["position_rms_m"]
    assert c["coupled"]["velocity_rms_mps"] < c["cascade"]["velocity_rms_mps"]
    assert c["coupled"]["accel_bias_x"] == pytest.approx(0.2, abs=0.02)


#: With EstimatorConfig.replay()'s cautious noise, logs where the coupled filter's tilt
#: difference to the autopilot is larger than the cascade's, with the measured excess [deg]:
#: the 6 s of sample_log_small, whose inclinometer σ (0.03 rad) is about 60× what its NIS
#: says (0.0003 of its dof), so that the coupled filter hands the tilt to GPS and the
#: accelerometers, 0.006° further from EKF2 in pitch.
TILT_EXCESS = {"pyulog/sample_log_small.ulg": 0.0066}
#: Elsewhere, and everywhere with the noise matched to the log, the coupled filter's tilt is
#: the cascade's to this [deg] or closer to the autopilot: even without GPS the two differ by
#: a few 1e-4° (sample.ulg pitch), the coupled filter's updates meeting the covariance of up
#: to one covariance period before them where the cascade's attitude filter steps it to each
#: update first. With the compass's tilt from the first pass's estimate (replay's two
#: passes), coupled minus cascade is at most +0.00051° (sample.ulg pitch, matched noise) and
#: +0.00030° (sess005 pitch, default noise) where they agree.
SAME = 6e-4


@pytest.mark.parametrize("name", LOGS)
def test_coupled_tilt_against_the_autopilot(name: str) -> None:
    # Issue 14: the coupled filter's tilt difference to the autopilot ≤ the cascade's on each
    # log, with each filter's noise matched to the log; with the cautious default noise too,
    # but for the excess above.
    r = run_log(DATA / name)
    for axis in ("roll_rms_deg", "pitch_rms_deg"):
        matched = r["coupled"]["matched"][axis] - r["cascade"]["matched"][axis]
        assert matched <= SAME, (axis, r)
        default = r["coupled"]["default"][axis] - r["cascade"]["default"][axis]
        assert default <= TILT_EXCESS.get(name, 0.0) + SAME, (axis, r)
    for s in ("cascade", "coupled"):
        for sensor, ratio in r[s]["matched"]["nis_per_dof"].items():
            assert 0.8 <= ratio <= 1.25, (s, sensor, ratio)
