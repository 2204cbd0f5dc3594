"""The time-series export: the tables equal the run's arrays, Parquet, CSV and MCAP hold the
same values, pandas and the mcap reader open them, and docs/EXPORT.md lists the schema's
columns."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from helistate.export import TABLES, column_reference, tables
from helistate.replay import ReplayResult, replay
from helistate.synthetic import synthetic_flight_log, synthetic_recording

DOCS = Path(__file__).resolve().parents[1] / "docs" / "EXPORT.md"


@pytest.fixture(scope="module")
def result() -> ReplayResult:
    rec = synthetic_recording(seed=3, duration=20.0, gyro_rate=100.0, trajectory="manoeuvring")
    return replay(synthetic_flight_log(rec, origin=(47.3977, 8.5456, 488.0)))


def test_the_tables_are_the_runs_arrays(result: ReplayResult) -> None:
    data = tables(result.attitude, result.estimate, {"truth": result.log.truth})
    assert list(data) == [t for t in TABLES if t != "closed_loop"]
    for name, columns in data.items():
        assert list(columns) == [c.name for c in TABLES[name]], name
    est = data["estimate"]
    att = result.attitude
    assert np.array_equal(est["t"], att.t)
    assert np.array_equal(np.column_stack([est[f"q_{c}"] for c in "xyzw"]), att.quaternion)
    assert np.allclose(est["yaw_deg"], np.degrees(att.euler[:, 2]))
    # Position from the position run on the rows it shares; NaN before the first fix.
    pos = result.estimate
    assert pos.position is not None
    rows = np.searchsorted(att.t, pos.t)
    assert np.array_equal(est["north_m"][rows], pos.position[:, 0])
    assert np.isnan(est["north_m"][: rows[0]]).all() and rows[0] > 0
    aiding = data["aiding"]
    n = sum(len(getattr(pos, s).t) for s in ("inclinometer", "compass", "gps", "gps_velocity"))
    assert len(aiding["t"]) == n and bool(np.all(np.diff(aiding["t"]) >= 0))
    assert set(aiding["status"]) <= {"accepted", "rejected", "not_initialised", "reset"}
    gps = aiding["sensor"] == "gps"
    assert np.array_equal(aiding["nis"][gps], pos.gps.nis, equal_nan=True)
    ref = data["reference_attitude"]
    assert set(ref["source"]) == {"truth"} and len(ref["t"]) == len(result.log.truth.attitude_t)


def test_parquet_csv_and_mcap_hold_the_same_values(result: ReplayResult, tmp_path: Path) -> None:
    from mcap.reader import make_reader

    result.export(tmp_path / "pq")
    result.export(tmp_path / "csv", "csv")
    result.export(tmp_path / "ts.mcap")
    for name in (t for t in TABLES if t != "closed_loop"):
        a = pd.read_parquet(tmp_path / "pq" / f"{name}.parquet")
        b = pd.read_csv(tmp_path / "csv" / f"{name}.csv")
        assert list(a.columns) == [c.name for c in TABLES[name]]
        assert a.shape == b.shape, name
        if len(a) == 0:  # a CSV of a header alone has no types to compare
            continue
        numeric = [c for c in a.columns if pd.api.types.is_numeric_dtype(a[c])]
        assert len(numeric) >= len(a.columns) - 2
        assert np.array_equal(a[numeric].to_numpy(), b[numeric].to_numpy(), equal_nan=True)
    import pyarrow.parquet as pq

    meta = pq.read_schema(tmp_path / "pq" / "estimate.parquet").metadata
    assert meta[b"helistate_export_schema"] == b"1" and meta[b"source"] == b"synthetic"
    estimate = pd.read_parquet(tmp_path / "pq" / "estimate.parquet")
    with (tmp_path / "ts.mcap").open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        counts = {
            c.topic: summary.statistics.channel_message_counts[i]
            for i, c in summary.channels.items()
        }
        assert counts["/helistate/estimate"] == len(estimate)
        assert "/helistate/aiding/gps" in counts and "/helistate/reference_attitude/truth" in counts
        schema = json.loads(summary.schemas[summary.channels[1].schema_id].data)
        assert schema["properties"]["roll_deg"]["description"].endswith("[deg]")
        rows = [
            json.loads(m.data)
            for _, _, m in reader.iter_messages(topics=["/helistate/estimate"], log_time_order=True)
        ]
    assert [r["roll_deg"] for r in rows] == estimate["roll_deg"].tolist()
    # NaN is null in JSON: the rows before the first fix have no position.
    assert rows[0]["north_m"] is None


def test_the_docs_list_the_schemas_columns() -> None:
    assert column_reference() in DOCS.read_text()


def test_replay_export_from_the_command_line(tmp_path: Path) -> None:
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from dataflash import write_synthetic

    log = tmp_path / "flight.bin"
    rec = synthetic_recording(seed=2, duration=20.0, trajectory="manoeuvring")
    write_synthetic(log, rec, params={"COMPASS_DEC": 0.0, "COMPASS_AUTODEC": 0.0})
    out = tmp_path / "out"
    r = subprocess.run(
        ["helistate", "replay", str(log), "--export", "parquet", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert "time series: timeseries (parquet" in r.stdout
    frame = pd.read_parquet(out / "timeseries" / "estimate.parquet")
    assert len(frame) > 1000 and frame["t"].is_monotonic_increasing
    # The folder is one of the command's outputs, replaced as a whole by the next run.
    manifest = json.loads((out / ".helistate-outputs.json").read_text())
    assert "timeseries" in manifest["files"], manifest


def test_a_closed_loop_run_exports_its_estimate_truth_and_loop(tmp_path: Path) -> None:
    from helistate import Scenario
    from helistate.simulate import simulate

    r = simulate(Scenario.paper(), "filter", 0)
    r.export(tmp_path / "sim")
    est = pd.read_parquet(tmp_path / "sim" / "estimate.parquet")
    loop = pd.read_parquet(tmp_path / "sim" / "closed_loop.parquet")
    truth = pd.read_parquet(tmp_path / "sim" / "reference_attitude.parquet")
    assert len(est) == len(loop) == len(truth) == len(r.t)
    assert np.array_equal(est["north_m"].to_numpy(), r.estimate.position[:, 0], equal_nan=True)
    assert np.array_equal(loop["nees_attitude"].to_numpy(), r.nees[:, 0], equal_nan=True)
    assert np.array_equal(truth["q_w"].to_numpy(), r.truth.quaternion[:, 3])
    assert est["gyro_bias_x"].isna().all()  # a closed-loop run does not keep it
