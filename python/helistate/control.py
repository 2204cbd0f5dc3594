"""Control-design helpers backed by the Rust testbed."""

from __future__ import annotations

from dataclasses import dataclass

from numpy.typing import ArrayLike

from helistate import _native
from helistate._arrays import FloatArray, as_rows


@dataclass(frozen=True)
class CareSolution:
    """Stabilising solution of the continuous algebraic Riccati equation."""

    x: FloatArray
    k: FloatArray
    relative_residual: float


def care(
    a: ArrayLike,
    b: ArrayLike,
    q: ArrayLike,
    r: ArrayLike,
    initial: ArrayLike | None = None,
    tolerance: float = 1e-9,
) -> CareSolution:
    """Solves ``AᵀX + XA − X B R⁻¹ Bᵀ X + Q = 0`` in pure Rust (matrix sign function, then
    Newton–Kleinman), checking residual, symmetry, semidefiniteness and closed-loop
    stability. ``initial``, a stabilising solution of a nearby problem (e.g. the previous
    control frame's), starts Newton–Kleinman from it instead — the controller's warm path —
    and stops at a relative residual below ``tolerance`` (in (0, 0.01]) where the controller's
    12×4 fast path applies (the controller uses ``riccati_tolerance``, 1e-4); other sizes
    always stop at 1e-9. Raises ``ValueError`` saying why (e.g. a non-stabilisable pair)."""
    import numpy as np

    am = np.atleast_2d(np.asarray(a, dtype=np.float64))
    bm = np.atleast_2d(np.asarray(b, dtype=np.float64))
    n, m = am.shape[0], bm.shape[1]
    x0 = None if initial is None else as_rows("initial", initial, n)
    d = _native.care(
        as_rows("A", am, n),
        as_rows("B", bm, m),
        as_rows("Q", q, n),
        as_rows("R", r, m),
        x0,
        float(tolerance),
    )
    return CareSolution(d["x"], d["k"], float(d["relative_residual"]))
