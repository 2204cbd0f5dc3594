"""Output files are written to a temporary name and renamed (docs/DESIGN.md §7), with the
permissions any other new file would get (``mkstemp`` alone makes them owner-only)."""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any


def _umask() -> int:
    # The process umask can only be read by setting it; put it straight back.
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def _atomic(path: str | os.PathLike[str], mode: str) -> Iterator[IO[Any]]:
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        os.chmod(fd, 0o666 & ~_umask())
        with os.fdopen(fd, mode) as f:
            yield f
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_text(path: str | os.PathLike[str]) -> Iterator[IO[str]]:
    """A text file beside ``path`` that is renamed over it only if the block succeeds, so an
    exception or interrupt never leaves a half-written output."""
    with _atomic(path, "w") as f:
        yield f


@contextlib.contextmanager
def atomic_binary(path: str | os.PathLike[str]) -> Iterator[IO[bytes]]:
    """Binary counterpart of :func:`atomic_text`."""
    with _atomic(path, "wb") as f:
        yield f


def strict_json(value: Any) -> Any:
    """``value`` with every non-finite float replaced by ``None`` (JSON has no NaN or
    infinity; ``json.dump`` would write the invalid tokens ``NaN`` and ``Infinity``)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: strict_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [strict_json(v) for v in value]
    if hasattr(value, "tolist"):  # NumPy scalars and arrays
        return strict_json(value.tolist())
    return value


def write_json(path: str | os.PathLike[str], data: Any) -> None:
    """Strict JSON (non-finite numbers as ``null``), indented and sorted, written atomically."""
    with atomic_text(path) as f:
        json.dump(strict_json(data), f, indent=2, sort_keys=True, allow_nan=False)
        f.write("\n")


#: Largest configuration file read (scenario, estimator, campaign TOML): far above any real
#: one, and a bound on what a wrong path (a device, a log file) can make us read.
MAX_CONFIG_BYTES = 16 << 20


def read_config_text(path: str | os.PathLike[str]) -> str:
    """A configuration file's text: a regular UTF-8 file of at most :data:`MAX_CONFIG_BYTES`
    (``/dev/zero`` or a flight log given by mistake is refused, not read without bound)."""
    try:
        return _read_config_bytes(path).decode("utf-8")
    except UnicodeDecodeError as e:
        raise ValueError(f"{path}: not UTF-8 text ({e.reason} at byte {e.start})") from None


def read_config_toml(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A configuration file parsed as TOML (:func:`read_config_text`); errors name the file."""
    try:
        return tomllib.loads(read_config_text(path))
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"{path}: not valid TOML ({e})") from None


def _read_config_bytes(path: str | os.PathLike[str]) -> bytes:
    p = Path(path)
    try:
        st = p.stat()
    except OSError as e:
        raise ValueError(f"{path}: cannot read ({e.strerror})") from None
    if not p.is_file():
        raise ValueError(f"{path}: not a regular file")
    if st.st_size > MAX_CONFIG_BYTES:
        raise ValueError(
            f"{path}: {st.st_size} bytes is not a configuration file (limit {MAX_CONFIG_BYTES})"
        )
    with open(p, "rb") as f:
        data = f.read(MAX_CONFIG_BYTES + 1)
    if len(data) > MAX_CONFIG_BYTES:
        raise ValueError(f"{path}: longer than the {MAX_CONFIG_BYTES}-byte configuration limit")
    return data
