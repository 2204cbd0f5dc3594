"""The check scripts/embedded makes of the firmware against the host (embedded/compare.py) can
fail: a value beyond the scalar's tolerance, a different count, a NaN or a missing quantity."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest

_SPEC = importlib.util.spec_from_file_location(
    "embedded_compare", Path(__file__).parents[1] / "embedded" / "compare.py"
)
assert _SPEC is not None and _SPEC.loader is not None
compare = importlib.util.module_from_spec(_SPEC)
_SPEC.loader.exec_module(compare)

HOST = {"position": ["1.5e1", "-2.0e0"], "counts": ["imu", "2001"]}


def test_equal_outputs_pass_with_no_difference() -> None:
    assert compare.mismatches(dict(HOST), HOST, 1e-12) == (0.0, [])


@pytest.mark.parametrize(
    ("firmware", "tol", "what"),
    [
        ({"position": ["1.5000002e1", "-2.0e0"], "counts": ["imu", "2001"]}, 1e-12, "position[0]"),
        ({"position": ["1.5e1", "nan"], "counts": ["imu", "2001"]}, 1e-5, "position[1]"),
        ({"position": ["1.5e1", "-2.0e0"], "counts": ["imu", "2000"]}, 1e-5, "counts"),
        ({"position": ["1.5e1"], "counts": ["imu", "2001"]}, 1e-5, "position"),
        ({"counts": ["imu", "2001"]}, 1e-5, "printed"),
        ({}, 1e-5, "printed"),
    ],
)
def test_a_difference_fails_and_names_the_value(
    firmware: dict[str, list[str]], tol: float, what: str
) -> None:
    _, failed = compare.mismatches(firmware, HOST, tol)
    assert failed and what in failed[0], failed


def test_a_nan_is_the_worst_difference() -> None:
    fw = {"position": ["nan", "-2.0e0"], "counts": ["imu", "2001"]}
    assert compare.mismatches(fw, HOST, 1e-5)[0] == math.inf


def test_a_difference_within_the_tolerance_passes() -> None:
    fw = {"position": ["1.5000001e1", "-2.0e0"], "counts": ["imu", "2001"]}
    worst, failed = compare.mismatches(fw, HOST, 1e-5)
    assert failed == [] and worst == pytest.approx(1e-6 / 1.5000001e1, rel=1e-6)


def test_the_stripped_core_must_equal_the_full_one_to_the_last_bit() -> None:
    # scripts/embedded compares the host run of the firmware's core (no optional features)
    # with the default build's at tolerance 0, naming both runs.
    stripped = {"position": ["1.5000000000000002e1", "-2.0e0"], "counts": ["imu", "2001"]}
    names = ("stripped core", "full core")
    _, failed = compare.mismatches(stripped, HOST, 0.0, names)
    assert failed == [
        "position[0]: stripped core 15.000000000000002, full core 15.0 (relative 1.2e-16)"
    ]
    assert compare.mismatches(dict(HOST), HOST, 0.0, names) == (0.0, [])


def test_the_firmwares_vector_table_is_not_the_estimators_flash() -> None:
    names = ["__INTERRUPTS", "__EXCEPTIONS", "__RESET_VECTOR", "__rustc::rust_begin_unwind"]
    assert all(n.startswith(compare.ESTIMATOR) and n.startswith(compare.FIRMWARE) for n in names)
    assert not "__aeabi_dadd".startswith(compare.FIRMWARE)
