"""Every kind of report the CLI writes, opened in headless Chromium as a reader would: each
embedded figure decoded and shown, each interactive plot rendered with a non-zero canvas, no
console error; a full-page screenshot of each is kept under the test's folder. Chromium and
its driver come from Debian (scripts/setup installs them); without them these tests skip on a
user's machine and fail under CI."""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from browser import Rendered, chromium_available, open_report
from shared_data import shared_data

import helistate
from helistate.cli import main

if not chromium_available():
    if os.environ.get("CI") == "true":
        raise RuntimeError("CI=true but chromium/chromedriver are missing (scripts/setup)")
    pytest.skip("headless Chromium not installed", allow_module_level=True)


def rendered(tmp_path: Path, argv: list[str]) -> Rendered:
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)]) == 0
    page = out / "report.html"
    # Self-contained: the page names no file beside it as a source.
    text = page.read_text()
    assert 'src="data:image/png;base64,' in text and '<img src="fig' not in text
    return open_report(page, tmp_path / "screenshot.png")


def check(r: Rendered, images: int, plots: int = 0) -> None:
    assert len(r.images) == images
    for img in r.images:
        assert img["width"] > 0 and img["shown"] > 0, img  # decoded and laid out
        assert not str(img["alt"]).startswith("/"), img  # a caption, not a path
    assert len(r.plots) >= plots
    for p in r.plots:
        assert p["width"] > 100 and p["height"] > 100, p
    assert r.console_errors == []
    assert r.screenshot.stat().st_size > 10_000


def synthetic_bin(tmp_path: Path) -> Path:
    sys.path.insert(0, str(Path(__file__).parent))
    from dataflash import write_synthetic

    path = tmp_path / "flight.bin"
    write_synthetic(path, helistate.synthetic_recording(seed=5, duration=20.0))
    return path


def campaign_file(tmp_path: Path) -> Path:
    f = tmp_path / "campaign.toml"
    f.write_text(
        '[campaign]\nseeds = 2\n[scenario]\nvehicle = "xcell"\nduration = 2.0\n'
        '[[sweep]]\nfield = "sensors.gps.sigma"\nvalues = [0.05, 0.2]\n'
    )
    return f


CASES: dict[str, tuple[Callable[[Path], list[str]], int, int]] = {
    "paper": (lambda _: ["paper", "--duration", "4"], 4, 0),
    "simulate": (
        lambda _: [
            "simulate",
            str(Path(__file__).parents[1] / "scenarios" / "gps_latency_compensated.toml"),
            "--duration",
            "4",
        ],
        3,
        0,
    ),
    "montecarlo": (
        lambda _: ["montecarlo", "--runs", "3", "--duration", "3", "--vehicle", "xcell"],
        1,
        0,
    ),
    "replay_ulog": (
        lambda _: [
            "replay",
            str(shared_data() / "pyulog" / "sample_logging_tagged_and_default_params.ulg"),
        ],
        3,  # attitude, position, vibration
        13,
    ),
    "campaign": (lambda tmp: ["campaign", str(campaign_file(tmp)), "--serial", "--quiet"], 2, 0),
    "replay_bin": (lambda tmp: ["replay", str(synthetic_bin(tmp))], 3, 13),
    # Two seeds, no real logs (the folder given holds none): the figure and the tables.
    "compare": (lambda tmp: ["compare", "--runs", "2", "--data", str(tmp)], 1, 0),
    "allan_xio": (
        lambda _: [
            "allan",
            str(shared_data() / "xio_fusion" / "sensor_data.csv"),
            "--preset",
            "xio",
            "--window",
            "0:9.5",  # its static start; rotations about each axis follow
        ],
        1,
        0,
    ),
}


@pytest.mark.parametrize("name", CASES)
def test_report_renders_in_a_browser(name: str, tmp_path: Path) -> None:
    argv, images, plots = CASES[name]
    check(rendered(tmp_path, argv(tmp_path)), images, plots)
