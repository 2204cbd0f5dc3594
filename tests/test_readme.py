"""The README's code runs as written: every ```python block is executed in a fresh folder,
and every ``helistate`` command of its ```sh blocks goes through the CLI (with the example
inputs ``flight.ulg``, ``static.csv`` and ``00000042.BIN`` standing for recorded files of
../shared/data and ``bag/`` for a ROS 2 bag of a simulated flight written here, and
outputs under the test's folder). The other shell lines are ``scripts/paper`` and
``scripts/test`` (the suite itself; the paper run is test_cli's) and benchmark commands, which
the benchmarks section says how to run."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest
from shared_data import DATA, shared_data

from helistate.cli import main

README = Path(__file__).resolve().parents[1] / "README.md"
_BLOCK = re.compile(r"^```(\w+)\n(.*?)^```$", re.S | re.M)
#: The README's example inputs, and the recorded files that stand for them.
EXAMPLES = {
    "flight.ulg": DATA / "pyulog" / "sample_logging_tagged_and_default_params.ulg",
    "static.csv": DATA / "xio_fusion" / "sensor_data.csv",
    "00000042.BIN": DATA / "external" / "dronekit_la_log171.bin",
}


def ros2_bag(folder: Path) -> Path:
    """A ROS 2 bag of a simulated flight, its IMU on MAVROS's topic: the README's ``bag/``."""
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from telemetry import write_rosbag

    from helistate.synthetic import synthetic_flight_log, synthetic_recording

    rec = synthetic_recording(seed=1, duration=20.0, gyro_rate=100.0, trajectory="manoeuvring")
    log = synthetic_flight_log(rec, origin=(47.3977, 8.5456, 488.0))
    bag = folder / "bag"
    write_rosbag(bag, log, "sqlite3", imu_topic="/mavros/imu/data_raw")
    return bag


def blocks(language: str) -> list[str]:
    return [code for lang, code in _BLOCK.findall(README.read_text()) if lang == language]


def commands() -> list[str]:
    lines = [line.split("#")[0].strip() for code in blocks("sh") for line in code.splitlines()]
    return [line for line in lines if line.startswith(".venv/bin/helistate ")]


def test_the_readme_has_the_blocks_this_test_runs() -> None:
    assert len(blocks("python")) >= 2 and len(commands()) >= 4


@pytest.mark.parametrize("code", blocks("python"), ids=lambda c: c.splitlines()[0][:40])
def test_python_block_runs(code: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    exec(compile(code, str(README), "exec"), {"__name__": "__readme__"})


@pytest.mark.parametrize("command", commands())
def test_shell_command_runs(command: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    repo = README.parent
    argv = shlex.split(command)[1:]
    if any(a in EXAMPLES for a in argv):
        shared_data()  # skips (fails under CI) without the files the examples stand for
    argv = [str(EXAMPLES.get(a, a)) for a in argv]
    argv = [str(ros2_bag(tmp_path)) if a == "bag/" else a for a in argv]
    # Scenario paths are the repository's; outputs go under this test's folder.
    argv = [str(repo / a) if a.startswith("scenarios/") else a for a in argv]
    monkeypatch.chdir(tmp_path)
    if "--config" in argv:  # the README's config comes from the allan command before it
        assert main(["allan", str(EXAMPLES["static.csv"]), "--out", "out/allan"]) == 0
    assert main(argv) == 0, command


@pytest.mark.parametrize("code", [c for c in blocks("toml") if "[campaign]" in c])
def test_campaign_blocks_are_valid_campaigns(code: str) -> None:
    import tomllib

    from helistate.campaign import CampaignSpec

    spec = CampaignSpec.from_dict(tomllib.loads(code))
    assert spec.runs()
