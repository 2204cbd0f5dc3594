"""A command's output folder written whole or not at all (docs/DESIGN.md §7).

Every file goes into a hidden staging folder beside the output folder; when the command has
written them all, the two folders are exchanged in one atomic ``renameat2(RENAME_EXCHANGE)``
(Linux; elsewhere two renames) and the old contents are removed. An interrupt, an exception or
a SIGTERM before that leaves the previous outputs as they were and removes the staging folder;
a staging folder left by a SIGKILL is removed by the next run into the same folder. A
manifest names the files a run wrote, so that a folder holding anything else (the user's own
files) is never swapped away.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from helistate._io import _umask, write_json

#: The list of files a run wrote, in its output folder.
MANIFEST = ".helistate-outputs.json"
_STAGE = ".staging-"
_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swaps two paths (Linux ≥ 3.15 with glibc ≥ 2.28); False where unavailable."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    rc = renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if rc == 0:
        return True
    errno = ctypes.get_errno()
    if errno in (22, 38, 95):  # EINVAL, ENOSYS, EOPNOTSUPP: no exchange on this filesystem
        return False
    raise OSError(errno, os.strerror(errno), str(b))


def _ours(out: Path) -> set[str]:
    """The names in ``out`` that an earlier run wrote (its manifest, and the manifest itself)."""
    try:
        listed = json.loads((out / MANIFEST).read_text(encoding="utf-8"))["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return set()
    return {str(n) for n in listed} | {MANIFEST}


def _check_owned(out: Path) -> None:
    if not out.exists():
        return
    if not out.is_dir():
        raise ValueError(f"{out}: exists and is not a folder")
    foreign = sorted(p.name for p in out.iterdir() if p.name not in _ours(out))
    if foreign:
        shown = ", ".join(foreign[:5]) + (", ..." if len(foreign) > 5 else "")
        raise ValueError(
            f"{out}: holds files that no helistate run wrote ({shown}); outputs replace the "
            "whole folder, so give an empty or new one (or delete these)"
        )


def _remove_stale_stages(out: Path) -> None:
    """Staging folders of this output left by a killed run (SIGKILL cannot be handled)."""
    for p in out.parent.glob(f".{out.name}{_STAGE}*"):
        if p.is_dir():
            shutil.rmtree(p, ignore_errors=True)


@contextlib.contextmanager
def staged_output(out: str | os.PathLike[str]) -> Iterator[Path]:
    """A staging folder to write every output into; on a clean exit it becomes ``out``
    (whose previous contents are removed), on any other it is removed and ``out`` is as it
    was. Raises ValueError before anything is written if ``out`` holds foreign files."""
    target = Path(out).resolve()
    target.parent.mkdir(parents=True, exist_ok=True)
    _check_owned(target)
    _remove_stale_stages(target)
    stage = Path(tempfile.mkdtemp(prefix=f".{target.name}{_STAGE}", dir=target.parent))
    try:
        os.chmod(stage, 0o777 & ~_umask())  # mkdtemp makes it owner-only
        yield stage
        write_json(stage / MANIFEST, {"files": sorted(p.name for p in stage.iterdir())})
        if not target.exists():
            os.rename(stage, target)
        elif not _exchange(stage, target):
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}{_STAGE}", dir=target.parent))
            os.rename(target, old / "previous")
            os.rename(stage, target)
            stage = old
    finally:
        # After the exchange the staging path holds the previous outputs.
        shutil.rmtree(stage, ignore_errors=True)
