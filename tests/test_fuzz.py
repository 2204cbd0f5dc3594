"""Fuzz targets, one per entry point (issue 16): the batch estimate, each log reader, and the
configuration and scenario readers. Each feeds generated inputs and asserts the project's
bad-input rule: a result that is finite and sane, or a ``ValueError`` (``LogError`` for logs)
whose message names the field — never another exception, a panic or a silent NaN.

CI runs the ``ci`` profile: derandomised (the same examples every run) and bounded, about a
minute in all. ``HELISTATE_FUZZ=long`` explores afresh with many more examples; whatever it
finds is fixed and its input kept below as an ``@example`` (the regression corpus), or for
the readers as a mutation recipe in ``tests/fuzz_corpus/readers.json`` (recipes, not bytes:
the logs they mutate stay in ``../shared/data``).
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import helistate
from helistate.config import EstimatorConfig
from helistate.io.readers import LogError, read_log
from helistate.scenario import Scenario
from helistate.sensorlog import STREAM_COLUMNS, SensorLog

sys.path.insert(0, str(Path(__file__).parent))
from dataflash import write_synthetic
from shared_data import shared_data

settings.register_profile(
    "ci",
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    database=None,
)
settings.register_profile("long", max_examples=5000, deadline=None, database=None)
settings.load_profile("long" if os.environ.get("HELISTATE_FUZZ") == "long" else "ci")
LONG = os.environ.get("HELISTATE_FUZZ") == "long"

CORPUS = Path(__file__).parent / "fuzz_corpus" / "readers.json"
#: "field: ...", "stream.t[12]: ...": a non-empty name, then a colon (the key may be any
#: string the user wrote, e.g. "0" or "1e300duration").
FIELD = r"^[^:]+: \S"

# Numbers as a hostile user would give them: ordinary values, the edges of float64, NaN.
nasty_floats = st.one_of(
    st.floats(-20.0, 20.0),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, 1e16, 1.7e9, 5e-324]),
)


@st.composite
def sensor_logs(draw: st.DrawFn) -> SensorLog:
    streams: dict[str, Any] = {}
    for name, cols in STREAM_COLUMNS.items():
        n = draw(st.integers(0, 40))
        if n == 0:
            continue
        start = draw(st.sampled_from([0.0, 1.7e9, 1e12, -5.0]))
        steps = draw(
            st.lists(
                st.one_of(st.just(0.01), st.floats(0.0, 2.0), st.sampled_from([0.0, 1e9, -1.0])),
                min_size=n,
                max_size=n,
            )
        )
        t = start + np.cumsum(steps)
        shape = (n, cols) if cols else (n,)
        typical = {
            "gyro": 0.5,
            "accel": 9.8,
            "inclinometer": 0.3,
            "compass": 1.0,
            "gps": 5.0,
            "gps_velocity": 2.0,
            "baro": 50.0,
        }[name]
        if draw(st.booleans()):
            values = np.array(draw(st.lists(nasty_floats, min_size=n * max(cols, 1))))
            values = values[: n * max(cols, 1)].reshape(shape)
        else:
            seed = draw(st.integers(0, 2**32 - 1))
            values = typical * np.random.default_rng(seed).standard_normal(shape)
            if name == "accel":
                values[:, 2] -= 9.8
        streams[name] = (t, values)
    return SensorLog(**streams)


def _log_or_error(build: Any) -> SensorLog | None:
    try:
        return build()
    except ValueError as e:
        assert _names_a_field(str(e)), str(e)
        return None


def _names_a_field(message: str) -> bool:
    return re.match(FIELD, message) is not None


@given(st.data())
@settings(max_examples=5000 if LONG else 500)
@example(None)  # the reproducers, replayed every run
def test_fuzz_estimate(data: st.DataObject | None) -> None:
    if data is None:
        g = np.array([[0.0, 0.0, 1e160]] + [[0.0, 0.0, 0.1]] * 9)
        cases = [SensorLog(gyro=(np.arange(10) * 0.01, g))]
    else:
        drawn = _log_or_error(lambda: data.draw(sensor_logs()))
        cases = [drawn] if drawn is not None else []
    for log in cases:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                est = helistate.estimate(log)
            except ValueError as e:
                assert _names_a_field(str(e)), str(e)
                continue
        # Where there is an estimate it is a finite unit quaternion and a finite state.
        q = est.quaternion
        assert np.isfinite(q).all()
        assert np.allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-9)
        assert np.isfinite(est.gyro_bias).all()
        if est.position is not None:
            assert np.isfinite(est.position).all() and np.isfinite(est.velocity).all()
        assert not np.isnan(est.attitude_sigma).any()


config_values = st.one_of(
    nasty_floats,
    st.integers(-(10**30), 10**30),
    st.text(max_size=8),
    st.booleans(),
    st.none(),
    st.lists(nasty_floats, max_size=4),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)


@given(
    st.dictionaries(
        st.one_of(st.sampled_from(list(EstimatorConfig.paper().to_dict())), st.text(max_size=12)),
        config_values,
        max_size=4,
    )
)
@settings(max_examples=5000 if LONG else 400)
@example({"integrator": 3})  # used to be "'int' object is not an instance of 'str'"
@example({"initial_bias": 3})  # used to be a bare TypeError
@example({"gps_sigma": 1e200, "attitude_coupling_time": 1e-300})
@example({"": None})  # found: the error began ": unknown field ``", naming nothing
@example({":": None})
@example({"initial_velocity": "000"})  # found: named initial_velocity[0], which is right
@example({"max_specific_force": 20.0})  # found: a narrow range, refused at the sample
@example({"estimate_accel_bias": "no"})  # found: read as true (any value's truth was taken)
def test_fuzz_estimator_config(d: dict[str, Any]) -> None:
    try:
        cfg = EstimatorConfig.from_dict(d)
    except ValueError as e:
        # Names the key the user wrote (any string, even ":") or the table.
        message = str(e)
        named = message.startswith("estimator: ") or any(
            message.startswith(k) and message[len(k) : len(k) + 2] in (": ", "[0", "[1", "[2")
            for k in d
        )
        assert named, message
        return
    for name, v in cfg.to_dict().items():
        if isinstance(v, float):
            assert math.isfinite(v), name
    # What is accepted runs: a short synthetic recording gives finite estimates, or an error
    # naming a sample the configuration refuses (a sensor range narrower than the motion).
    rec = helistate.synthetic_recording(seed=1, duration=3.0)
    try:
        est = helistate.estimate(rec.sensor_log(), cfg)
    except ValueError as e:
        assert re.match(r"^(gyro|accel)\[\d+\]: value .* exceeds max_", str(e)), str(e)
        return
    assert np.isfinite(est.quaternion).all()
    if est.position is not None:
        assert np.isfinite(est.position).all()


toml_fragments = st.sampled_from(
    [
        "duration = ",
        "dynamics_step = ",
        "control_rate = ",
        "[sensors.gps]\nrate = ",
        "[sensors.gps.faults]\ndropouts = [[0.0, ",
        "[estimator]\ngps_sigma = ",
        "[sensors.imu]\ngyro_bias = [",
        "[command]\nstart = ",
        "vehicle = ",
        "[[command.steps]]\n",
        "\n",
        "]",
        '"xcell"',
        "1e300",
        "-1",
        "nan",
        "inf",
        "0.0",
        "2.5",
    ]
)


@given(st.lists(toml_fragments, max_size=8).map("".join))
@settings(max_examples=5000 if LONG else 300)
@example("duration = 1e300\n")
@example("[sensors.compass.faults]\ndropouts = [[0.0, 1e9]]\n")
def test_fuzz_scenario_toml(text: str) -> None:
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scenario.toml"
        path.write_text(text)
        try:
            sc = Scenario.from_toml(path)
        except ValueError as e:
            message = str(e)
            assert _names_a_field(message) or message.startswith(str(path)), message
            return
    assert math.isfinite(sc.duration) and sc.duration > 0


# ---------------------------------------------------------------- readers


def _sources(tmp: Path) -> dict[str, bytes]:
    """Small logs of each format: a real ULog, a real px4log's first part, a synthetic
    DataFlash log written by the test writer."""
    bin_path = tmp / "flight.bin"
    write_synthetic(bin_path, helistate.synthetic_recording(seed=2, duration=4.0))
    px4 = (shared_data() / "trex550_sysid_px4log" / "2016-08-09_11_35_37.px4log").read_bytes()
    return {
        "ulg": (shared_data() / "pyulog" / "sample_log_small.ulg").read_bytes(),
        "px4log": px4[: len(px4) // 20],
        "bin": bin_path.read_bytes(),
    }


def _mutate(data: bytes, recipe: list[list[int]]) -> bytes:
    """Applies ``[kind, offset, value]`` edits: 0 XOR a byte, 1 delete ``value`` bytes,
    2 insert ``value`` copies of 0xFF, 3 overwrite 8 bytes with 0xFF (a stamp or a size)."""
    b = bytearray(data)
    for kind, offset, value in recipe:
        i = offset % max(len(b), 1)
        if kind == 0:
            b[i] ^= value & 0xFF or 1
        elif kind == 1:
            del b[i : i + value % 64]
        elif kind == 2:
            b[i:i] = b"\xff" * (value % 64)
        else:
            b[i : i + 8] = b"\xff" * 8
    return bytes(b)


def _check_read(path: Path) -> None:
    try:
        log = read_log(path)
    except LogError as e:
        assert str(e).startswith(str(path)), str(e)
        return
    for name in ("imu_t", "gyro", "accel", "mag_t", "mag", "gps_t", "gps"):
        a = getattr(log, name)
        assert np.isfinite(a).all(), name
    assert np.all(np.diff(log.imu_t) > 0)
    assert np.abs(log.gyro).max(initial=0.0) <= 70.0
    assert log.duration < 1e6, log.duration


recipes = st.lists(
    st.tuples(st.integers(0, 3), st.integers(0, 2**31), st.integers(0, 255)).map(list),
    min_size=1,
    max_size=12,
)


@pytest.fixture(scope="module")
def sources(tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    return _sources(tmp_path_factory.mktemp("fuzz_sources"))


@pytest.mark.parametrize("kind", ["ulg", "px4log", "bin"])
def test_fuzz_readers(kind: str, sources: dict[str, bytes], tmp_path: Path) -> None:
    path = tmp_path / f"mutated.{kind}"

    @given(recipes)
    @settings(max_examples=3000 if LONG else 150)
    def one(recipe: list[list[int]]) -> None:
        path.write_bytes(_mutate(sources[kind], recipe))
        try:
            _check_read(path)
        except AssertionError:
            print(json.dumps({"kind": kind, "recipe": recipe}))  # for the corpus
            raise

    one()


def test_reader_regression_corpus(sources: dict[str, bytes], tmp_path: Path) -> None:
    """Every mutation the fuzzer ever found a bug with, replayed."""
    entries = json.loads(CORPUS.read_text())
    assert entries, "the corpus is empty"
    for i, entry in enumerate(entries):
        path = tmp_path / f"corpus{i}.{entry['kind']}"
        path.write_bytes(_mutate(sources[entry["kind"]], entry["recipe"]))
        _check_read(path)
