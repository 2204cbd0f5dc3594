"""What the readers built on pymavlink share."""

from __future__ import annotations

import contextlib


def close(connection: object) -> None:
    """Closes a pymavlink log connection (its file), whatever state the read left it in."""
    method = getattr(connection, "close", None)
    if callable(method):
        with contextlib.suppress(Exception):
            method()
