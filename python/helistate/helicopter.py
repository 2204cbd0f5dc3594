"""The helicopter testbed from Python (model in Rust: crates/helistate-sim/src/heli)."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from helistate import _native
from helistate._arrays import FloatArray, as_rows
from helistate._io import read_config_text


@dataclass(frozen=True)
class TrimResult:
    """A trimmed straight-flight condition (rad, W, N, m/s). ``theta0`` is the main rotor's
    root pitch, ``theta0t`` the tail rotor's pitch at 0.75 R (the reading of CR-177476's
    hover value)."""

    theta0: float
    theta1s: float
    theta1c: float
    theta0t: float
    phi: float
    theta: float
    power: float
    residual: float
    details: dict[str, Any]

    @property
    def controls(self) -> FloatArray:
        """``[θ0, θ1s, θ1c, θ0T]`` [rad]."""
        return np.array([self.theta0, self.theta1s, self.theta1c, self.theta0t])


class Helicopter:
    """A nonlinear 6-DOF single-main-rotor helicopter: ``Helicopter.load("a109" | "xcell" |
    path)``."""

    def __init__(self, native: _native.Helicopter) -> None:
        self._h = native

    @classmethod
    def load(cls, name_or_path: str | os.PathLike[str]) -> Helicopter:
        """A built-in set (``"a109"``, ``"xcell"``) or a TOML parameter file."""
        s = str(name_or_path)
        if s in ("a109", "xcell"):
            return cls(_native.Helicopter(name=s))
        path = Path(s)
        if not path.exists():
            raise ValueError(f"{s}: neither a built-in helicopter (a109, xcell) nor a file")
        return cls(_native.Helicopter(toml=read_config_text(path)))

    @property
    def name(self) -> str:
        """Display name of the parameter set."""
        return self._h.name

    def trim(
        self, airspeed: float = 0.0, climb_rate: float = 0.0, sideslip: float = 0.0
    ) -> TrimResult:
        """Steady straight flight at ``airspeed`` [m/s], ``climb_rate`` [m/s, up] and
        ``sideslip`` [rad]; raises ``ValueError`` if trim does not converge."""
        d = self._h.trim(float(airspeed), float(climb_rate), float(sideslip))
        return TrimResult(
            d["theta0"],
            d["theta1s"],
            d["theta1c"],
            d["theta0t"],
            d["phi"],
            d["theta"],
            d["power"],
            d["residual"],
            d,
        )

    def linearize(self, trim: TrimResult) -> tuple[FloatArray, FloatArray]:
        """``(A, B)`` of ``[u v w p q r φ θ ψ]`` and ``[θ0 θ1s θ1c θ0T]`` about ``trim``."""
        return self._h.linearize(trim.details)

    def simulate_open_loop(
        self, trim: TrimResult, controls: ArrayLike, dt: float = 0.005
    ) -> FloatArray:
        """States ``(n+1, 13)`` [x y z, u v w, qx qy qz qw, p q r] from ``trim`` under
        ``controls`` ``(n, 4)`` [rad], one row per step of ``dt``."""
        return self._h.simulate(trim.details, as_rows("controls", controls, 4), float(dt))
