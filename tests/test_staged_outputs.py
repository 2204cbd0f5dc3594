"""An interrupted command never mixes the outputs of two runs (issue 16): SIGINT or SIGTERM
during ``helistate paper`` leaves the previous complete outputs, a finished run leaves only
its own, and nothing hidden is left behind."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from helistate import cli
from helistate._staging import MANIFEST, staged_output


def _snapshot(folder: Path) -> dict[str, str]:
    return {
        p.name: hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.iterdir())
        if p.is_file()
    }


def _copy(previous: Path, tmp_path: Path) -> Path:
    """A folder holding a copy of the previous run's outputs."""
    out = tmp_path / "out"
    out.mkdir()
    for p in previous.iterdir():
        (out / p.name).write_bytes(p.read_bytes())
    return out


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.parent.iterdir() if p.name.startswith("."))


@pytest.fixture(scope="module")
def previous(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A complete short paper run, the outputs an interrupted run must leave alone."""
    out = tmp_path_factory.mktemp("paper") / "out"
    assert cli.main(["paper", "--out", str(out), "--duration", "3"]) == 0
    return out


def _sigint_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_during_paper_leaves_the_previous_outputs(
    previous: Path, tmp_path: Path, sig: signal.Signals
) -> None:
    out = _copy(previous, tmp_path)
    before = _snapshot(out)
    proc = subprocess.Popen(
        [sys.executable, "-m", "helistate.cli", "paper", "--out", str(out), "--duration", "28"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        # A job started in the background by a non-interactive shell inherits SIGINT ignored
        # (POSIX), and Python then keeps it so: the command must see the signal as a user's
        # Ctrl-C sends it, whatever started the test run.
        preexec_fn=_sigint_default,
    )
    assert proc.stdout is not None
    first = proc.stdout.readline()  # the first progress line: the run is computing
    assert first, proc.stderr.read() if proc.stderr else ""
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == (130 if sig == signal.SIGINT else 143), err
    assert "the output folder was left as it was" in err
    assert _snapshot(out) == before
    assert _leftovers(out) == []


def test_an_interrupt_while_writing_leaves_the_previous_outputs(
    previous: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The last file of the run (the report) fails after the figures and metrics are written:
    # none of them may appear beside the previous run's.
    out = _copy(previous, tmp_path)
    before = _snapshot(out)
    import helistate.report

    def interrupted(*args: object, **kwargs: object) -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(helistate.report, "write_report", interrupted)
    assert cli.main(["paper", "--out", str(out), "--duration", "2", "--seed", "9"]) == 130
    assert _snapshot(out) == before
    assert _leftovers(out) == []


def test_a_finished_run_leaves_only_its_own_files(tmp_path: Path) -> None:
    # simulate writes quaternion and position figures with noise and not without: the second,
    # noise-free run into the same folder must not keep the first run's figures.
    from helistate.scenario import Scenario

    scenario = tmp_path / "xcell.toml"
    Scenario.paper("xcell").replace(duration=2.0).to_toml(scenario)
    out = tmp_path / "sim"
    assert cli.main(["simulate", str(scenario), "--out", str(out)]) == 0
    assert (out / "quaternion.png").exists()
    assert cli.main(["simulate", str(scenario), "--out", str(out), "--noise-free"]) == 0
    assert not (out / "quaternion.png").exists()
    assert (out / "attitude_height_controls.png").exists()
    assert (out / MANIFEST).exists()
    assert _leftovers(out) == []
    # The folder has the permissions of any new folder.
    mask = os.umask(0)
    os.umask(mask)
    assert out.stat().st_mode & 0o777 == 0o777 & ~mask


def test_a_folder_with_the_user_s_own_files_is_refused_before_anything_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "thesis.tex").write_text("do not delete")
    assert cli.main(["paper", "--out", str(out), "--duration", "2"]) == 2
    err = capsys.readouterr().err
    assert "holds files that no helistate run wrote (thesis.tex)" in err
    assert (out / "thesis.tex").read_text() == "do not delete"


def test_a_staging_folder_left_by_a_kill_is_removed_by_the_next_run(tmp_path: Path) -> None:
    out = tmp_path / "out"
    stale = tmp_path / ".out.staging-abc123"
    stale.mkdir()
    (stale / "fig1.png").write_bytes(b"half")
    with staged_output(out) as stage:
        (stage / "a.txt").write_text("new")
    assert not stale.exists()
    assert (out / "a.txt").read_text() == "new"
