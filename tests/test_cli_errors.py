"""Every user error of the CLI is one line, ``helistate: error: …`` naming the file or field,
exit status 2 and no traceback (run as a real process, as a user would); help shows defaults;
output files get the permissions of the umask."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from helistate.cli import build_parser, main


def run(*argv: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "helistate.cli", *argv],
        capture_output=True,
        text=True,
        cwd=cwd,
        timeout=300,
    )


def assert_user_error(p: subprocess.CompletedProcess[str], *names: str) -> str:
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert "Traceback" not in p.stderr
    last = p.stderr.strip().splitlines()[-1]
    assert last.startswith("helistate: error: "), p.stderr
    for n in names:
        assert n in last, (n, last)
    return last


def test_missing_scenario_for_simulate(tmp_path: Path) -> None:
    assert_user_error(run("simulate", str(tmp_path / "nope.toml")), "nope.toml", "no such file")


def test_missing_input_for_allan(tmp_path: Path) -> None:
    assert_user_error(run("allan", str(tmp_path / "still.csv")), "still.csv", "no such file")


def test_a_folder_is_not_an_input(tmp_path: Path) -> None:
    assert_user_error(run("replay", str(tmp_path)), str(tmp_path), "not a regular file")


def test_out_naming_a_file(tmp_path: Path) -> None:
    f = tmp_path / "taken"
    f.write_text("x")
    p = run("paper", "--out", str(f), "--duration", "1")
    assert_user_error(p, "taken", "not a folder")
    assert f.read_text() == "x"


def test_runs_below_two_refused_before_any_work() -> None:
    p = run("montecarlo", "--runs", "0")
    assert_user_error(p, "--runs", "at least 2")
    assert p.stdout == ""  # no "0 runs of 15 s" first


def test_invalid_scenario_value_names_the_field(tmp_path: Path) -> None:
    sc = tmp_path / "s.toml"
    sc.write_text("[command]\ntheta_degs = 3.0\n")
    assert_user_error(run("simulate", str(sc), "--out", str(tmp_path / "o")), "theta_degs")


def test_unparseable_toml_names_the_file(tmp_path: Path) -> None:
    sc = tmp_path / "broken.toml"
    sc.write_text("[command\n")
    last = assert_user_error(run("paper", "--scenario", str(sc), "--out", str(tmp_path / "o")))
    assert "line 1" in last or "broken.toml" in last


def test_csv_matching_no_layout_lists_its_columns(tmp_path: Path) -> None:
    f = tmp_path / "imu.csv"
    f.write_text("time,wx,wy,wz,ax,ay,az\n0,0,0,0,0,0,1\n0.01,0,0,0,0,0,1\n")
    assert_user_error(run("allan", str(f), "--out", str(tmp_path / "o")), "imu.csv", "wx")
    p = run("allan", str(f), "--columns", "time,wx,wy,wz,ax,ay,az", "--out", str(tmp_path / "o"))
    assert_user_error(p, "gyro_unit", "accel_unit", "frame")


def test_a_one_row_csv_is_a_clear_error(tmp_path: Path) -> None:
    f = tmp_path / "one.csv"
    f.write_text("t_s,gyro_x_dps,gyro_y_dps,gyro_z_dps,acc_x_g,acc_y_g,acc_z_g\n0,0,0,0,0,0,1\n")
    assert_user_error(run("allan", str(f), "--out", str(tmp_path / "o")), "one.csv", "1 data row")


def test_debug_shows_the_traceback(tmp_path: Path) -> None:
    sc = tmp_path / "s.toml"
    sc.write_text("[command]\ntheta_degs = 3.0\n")
    p = run("--debug", "simulate", str(sc), "--out", str(tmp_path / "o"))
    assert p.returncode != 0 and "Traceback" in p.stderr


def test_help_shows_every_default() -> None:
    parser = build_parser()
    sub = parser._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    for command, option, default in [
        ("simulate", "--feedback", "filter"),
        ("paper", "--vehicle", "a109"),
        ("replay", "--settle", "2.0"),
        ("montecarlo", "--out", "out/montecarlo"),
        ("montecarlo", "--runs", "30"),
    ]:
        text = " ".join(sub[command].format_help().split())
        start = text.index(option, text.index("options:"))
        assert f"(default: {default})" in text[start : start + 300], (command, option)
    declination = " ".join(sub["replay"].format_help().split())
    assert "(default: the log's own" in declination
    assert ".bin" in " ".join(sub["replay"].format_help().split())


@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_outputs_follow_the_umask(tmp_path: Path, umask: int) -> None:
    old = os.umask(umask)
    try:
        out = tmp_path / "o"
        assert main(["paper", "--out", str(out), "--duration", "2"]) == 0
    finally:
        os.umask(old)
    for f in out.iterdir():
        assert f.stat().st_mode & 0o777 == 0o666 & ~umask, f
    json.loads((out / "metrics.json").read_text())  # still the finished files
