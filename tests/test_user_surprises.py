"""Where the answer would surprise a user, the library says so: a warning for an estimate
without aiding, for a log without GPS and for aiding noise far from its innovations; a clear
error for angles out of range; strict JSON; a damaged log's reader chatter turned into one
warning; IMU CSVs read by preset (x-io's included) or by named columns."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from shared_data import shared_data

import helistate
from helistate._io import strict_json, write_json
from helistate.cli import main
from helistate.estimate import AidingResult, Estimate, Resets
from helistate.io import read_log
from helistate.io.imu_csv import CSV_PRESETS, detect_layout, read_imu_csv
from helistate.replay import NIS_WARNING_FACTOR, ReplayResult, replay, replay_warnings
from helistate.simulate import SimResult


def test_estimate_without_aiding_warns_why_it_is_empty() -> None:
    log = helistate.synthetic_recording(seed=0, duration=2.0).sensor_log()
    bare = helistate.SensorLog(gyro=log.gyro, accel=log.accel)
    with pytest.warns(UserWarning, match="no inclinometer and no compass"):
        est = helistate.estimate(bare)
    assert len(est.t) == 0


@pytest.mark.parametrize(
    ("stream", "value", "what"),
    [
        ("inclinometer", [45.0, 0.0], "roll 45 rad"),
        ("inclinometer", [0.0, 2.0], "pitch 2 rad"),
        ("compass", 7.0, "heading 7 rad"),
    ],
)
def test_angles_out_of_range_are_an_error(stream: str, value: object, what: str) -> None:
    t = np.array([0.0, 0.1, 0.2])
    good = np.zeros((3, 2)) if stream == "inclinometer" else np.zeros(3)
    bad = good.copy()
    bad[2] = value
    helistate.SensorLog(**{stream: (t, good)})  # in range: accepted
    with pytest.raises(ValueError, match=rf"{stream}\[2\]: {what} is outside"):
        helistate.SensorLog(**{stream: (t, bad)})


def test_json_is_strict(tmp_path: Path) -> None:
    data = {"a": math.inf, "b": [1.0, math.nan], "c": np.float64(2.5), "d": np.arange(2)}
    assert strict_json(data) == {"a": None, "b": [1.0, None], "c": 2.5, "d": [0, 1]}
    path = tmp_path / "x.json"
    write_json(path, data)

    def refuse(token: str) -> None:
        raise AssertionError(f"invalid JSON token {token}")

    assert json.loads(path.read_text(), parse_constant=refuse)["a"] is None


def nis_metrics(mean: float, dof: int) -> dict[str, object]:
    return {
        "nis": {"gps": {"samples": 100, "with_nis": 100, "nis_mean": mean, "dof": dof}},
        "heading": {"field": {}},
    }


def test_replay_warnings_name_the_factor() -> None:
    assert replay_warnings(nis_metrics(3.0, 3), 10) == []
    [cautious] = replay_warnings(nis_metrics(0.03, 3), 10)
    assert "gps" in cautious and "100× too cautious" in cautious
    [optimistic] = replay_warnings(nis_metrics(3.0 * (NIS_WARNING_FACTOR + 1), 3), 10)
    assert "4× too optimistic" in optimistic
    assert "no GPS fixes" in replay_warnings(nis_metrics(3.0, 3), 0)[0]


def test_real_log_without_gps_and_with_cautious_noise_is_warned_about() -> None:
    r = replay(read_log(shared_data() / "pyulog" / "sample.ulg"))
    w = r.metrics["warnings"]
    assert any("no GPS fixes" in x for x in w)
    assert any(x.startswith("inclinometer: mean NIS") and "too cautious" in x for x in w)


def test_damaged_dataflash_chatter_becomes_one_warning(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    sys.path.insert(0, str(Path(__file__).parent))
    from dataflash import write_synthetic

    path = tmp_path / "flight.bin"
    write_synthetic(path, helistate.synthetic_recording(seed=5, duration=10.0))
    data = bytearray(path.read_bytes())
    rng = np.random.default_rng(1)
    for i in rng.integers(2000, len(data), 30):
        data[i] ^= 0xFF
    damaged = tmp_path / "damaged.bin"
    damaged.write_bytes(bytes(data))
    log = read_log(damaged)
    printed = capfd.readouterr()
    assert "bad header" not in printed.out + printed.err
    # The chatter is one warning; the flips that landed in values and stamps are dropped, each
    # kind said once (sanity.sanitise).
    note, *repairs = log.warnings
    assert note.startswith("damaged.bin: ") and "corrupt bytes skipped" in note
    assert all(w.startswith("damaged.bin: dropped") or "stamps jump" in w for w in repairs)
    assert read_log(path).warnings == ()


def test_xio_csv_by_its_preset_and_by_detection() -> None:
    src = shared_data() / "xio_fusion" / "sensor_data.csv"
    t, gyro, accel = read_imu_csv(src, "xio")
    with open(src) as f:
        assert detect_layout(f.readline().strip().split(",")) == "xio"
    t2, gyro2, _ = read_imu_csv(src)
    assert np.array_equal(t, t2) and np.array_equal(gyro, gyro2)
    # At rest in its first second, in body FRD: specific force up, i.e. -g along z.
    still = t < 1.0
    f = accel[still].mean(axis=0)
    assert abs(f[2] + 9.80665) < 0.1 and np.hypot(f[0], f[1]) < 0.3
    assert np.abs(gyro[still]).max() < math.radians(2.0)  # rad/s now, not deg/s


def test_named_columns_and_units(tmp_path: Path) -> None:
    f = tmp_path / "imu.csv"
    rows = ["stamp_ms,a,b,c,d,e,g"] + [f"{10 * k},0.1,0,0,0,0,-9.8" for k in range(20)]
    f.write_text("\n".join(rows) + "\n")
    t, gyro, accel = read_imu_csv(
        f,
        columns=("stamp_ms", "a", "b", "c", "d", "e", "g"),
        gyro_unit="rad/s",
        accel_unit="m/s2",
        time_unit="ms",
        frame="frd",
    )
    assert t[1] == pytest.approx(0.01) and gyro[0, 0] == 0.1 and accel[0, 2] == -9.8
    assert set(CSV_PRESETS) == {"sensorfusion", "xio"}


def test_allan_on_the_xio_record_warns_that_it_moves_and_takes_a_window(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    src = shared_data() / "xio_fusion" / "sensor_data.csv"
    assert main(["allan", str(src), "--preset", "xio", "--out", str(tmp_path / "a")]) == 0
    assert "warning: the record moves" in capsys.readouterr().out
    out = tmp_path / "b"
    assert main(["allan", str(src), "--preset", "xio", "--window", "0:9.5", "--out", str(out)]) == 0
    assert "record moves" not in capsys.readouterr().out
    summary = json.loads((out / "allan.json").read_text())
    assert summary["duration_s"] == pytest.approx(9.5, abs=0.1)
    assert "Infinity" not in (out / "allan.json").read_text()


@pytest.mark.parametrize(
    "cls",
    [
        Estimate,
        AidingResult,
        Resets,
        SimResult,
        ReplayResult,
    ],
)
def test_help_explains_every_field(cls: type) -> None:
    doc = cls.__doc__ or ""
    assert "Attributes\n    ----------" in doc
    section = doc.split("----------", 1)[1]
    # numpydoc: "    name : type" or "    a, b : type" or "    a, b, c" (no type), at 4 spaces.
    heads = re.findall(r"^    (\w[\w, ]*?)(?: :.*)?$", section, re.M)
    documented = {n.strip() for head in heads for n in head.split(",")}
    missing = [f.name for f in dataclasses.fields(cls) if f.name not in documented]
    assert missing == []


@pytest.mark.parametrize(
    ("fault", "message"),
    [("shuffle", r"t\[\d+\]: time .* does not follow"), ("absurd", r"t\[500\]: a gap of")],
)
def test_allan_refuses_broken_timestamps(fault: str, message: str) -> None:
    # Shuffled rows or one absurd stamp made allan write a wrong estimator.toml (281 Hz for
    # a 99.9 Hz record) with exit 0.
    from helistate.allan import resample_uniform

    rng = np.random.default_rng(4)
    t = np.arange(2000) * 0.01
    if fault == "shuffle":
        t = t[rng.permutation(len(t))]
    else:
        t[500:] += 1e6  # one stamp jumps a million seconds ahead; the rest follow it
    with pytest.raises(ValueError, match=message):
        resample_uniform(t, rng.normal(size=(len(t), 3)))


@pytest.mark.parametrize("reader", ["scenario", "estimator", "campaign"])
def test_configuration_reads_are_bounded(reader: str, tmp_path: Path) -> None:
    # Reading /dev/zero as a scenario used to run until memory ran out.
    from helistate._io import MAX_CONFIG_BYTES
    from helistate.campaign import CampaignSpec
    from helistate.config import EstimatorConfig
    from helistate.scenario import Scenario

    read = {
        "scenario": Scenario.from_toml,
        "estimator": EstimatorConfig.from_toml,
        "campaign": CampaignSpec.from_toml,
    }[reader]
    with pytest.raises(ValueError, match="not a regular file"):
        read("/dev/zero")
    big = tmp_path / "big.toml"
    big.write_bytes(b"#" * (MAX_CONFIG_BYTES + 1))
    with pytest.raises(ValueError, match="is not a configuration file"):
        read(big)
    binary = tmp_path / "log.toml"
    binary.write_bytes(b"\xff\xfe\x00ULog")
    with pytest.raises(ValueError, match="not UTF-8"):
        read(binary)


def test_a_comment_with_line_breaks_still_reads_back(tmp_path: Path) -> None:
    from helistate.config import EstimatorConfig

    cfg = EstimatorConfig.replay()
    path = tmp_path / "e.toml"
    cfg.to_toml(path, ["first line\nsecond line\n[not a table]"])
    assert EstimatorConfig.from_toml(path) == cfg
    assert "# second line" in path.read_text()


def test_a_device_is_not_a_vehicle_or_a_csv(tmp_path: Path) -> None:
    # /dev/zero as a helicopter parameter file, in a scenario or a CSV used to be read until
    # memory ran out.
    from helistate.helicopter import Helicopter
    from helistate.scenario import Scenario

    with pytest.raises(ValueError, match="not a regular file"):
        Helicopter.load("/dev/zero")
    sc = tmp_path / "s.toml"
    sc.write_text('vehicle = "/dev/zero"\n')
    with pytest.raises(ValueError, match=r"vehicle: .*not a regular file"):
        Scenario.from_toml(sc)
    with pytest.raises(ValueError, match="not a regular file"):
        read_imu_csv("/dev/zero")
