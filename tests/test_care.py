"""helistate.care against SciPy's solve_continuous_are (test-only oracle) on random systems."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import solve_continuous_are

import helistate


def residual(a: np.ndarray, b: np.ndarray, q: np.ndarray, r: np.ndarray, x: np.ndarray) -> float:
    xgx = x @ b @ np.linalg.solve(r, b.T) @ x
    res = a.T @ x + x @ a - xgx + q
    return float(np.linalg.norm(res) / max(np.linalg.norm(q), np.linalg.norm(xgx)))


def test_two_hundred_random_stabilisable_systems() -> None:
    """Sizes 2–16 with 1–4 inputs. Every solution must have relative residual < 1e-8 (SciPy's
    own exceeds that on one of these, 5.8e-7 at cond(X) = 4e9) and agree with SciPy's to
    within what the two residuals and the conditioning allow."""
    rng = np.random.default_rng(2026)
    worst = 0.0
    for k in range(200):
        n = 2 + k % 15  # sizes 2–16
        m = 1 + k % 4
        a = rng.normal(size=(n, n))
        b = rng.normal(size=(n, m))  # generic: controllable, hence stabilisable
        c = rng.normal(size=(n, n))
        q = c.T @ c + 1e-3 * np.eye(n)
        r = np.diag(rng.uniform(0.1, 10.0, m))
        ours = helistate.care(a, b, q, r)
        ref = solve_continuous_are(a, b, q, r)
        assert ours.relative_residual < 1e-8
        assert residual(a, b, q, r, ours.x) < 1e-8
        rel = np.linalg.norm(ours.x - ref) / np.linalg.norm(ref)
        worst = max(worst, rel)
        # Two solutions with residuals ε₁, ε₂ may differ by about cond(X)·max(ε); random
        # single-input systems reach cond(X) ~ 1e9, so the bound scales with it.
        bound = max(
            1e-6,
            100.0 * np.linalg.cond(ref) * max(ours.relative_residual, residual(a, b, q, r, ref)),
        )
        assert rel < bound, (k, n, m, rel, bound)
        assert np.allclose(
            ours.k, np.linalg.solve(r, b.T @ ours.x), rtol=1e-9, atol=1e-12 * np.abs(ours.k).max()
        )
        assert np.all(np.linalg.eigvals(a - b @ ours.k).real < 0)
    print(f"worst relative difference from SciPy: {worst:.2e}")


def test_errors() -> None:
    a = np.diag([1.0, -1.0])
    b = np.array([[0.0], [1.0]])
    with pytest.raises(ValueError, match="care:"):
        helistate.care(a, b, np.eye(2), np.eye(1))
    with pytest.raises(ValueError, match="R must be"):
        helistate.care(np.eye(2) * -1, b, np.eye(2), -np.eye(1))
    with pytest.raises(ValueError, match="Q"):
        helistate.care(a, b, np.eye(3), np.eye(1))


def test_warm_start_reaches_the_same_solution() -> None:
    rng = np.random.default_rng(11)
    a = rng.standard_normal((12, 12))
    b = rng.standard_normal((12, 4))
    q, r = np.eye(12), 0.5 * np.eye(4)
    x0 = helistate.care(a, b, q, r).x
    a2 = 1.01 * a
    cold = helistate.care(a2, b, q, r)
    warm = helistate.care(a2, b, q, r, initial=x0)
    assert warm.relative_residual < 1e-8
    assert np.allclose(warm.x, cold.x, rtol=1e-7, atol=1e-9 * np.abs(cold.x).max())
    with pytest.raises(ValueError, match="initial"):
        helistate.care(a2, b, q, r, initial=np.eye(3))


@pytest.mark.parametrize(
    ("n", "m", "seed"), [(40, 10, 1), (100, 25, 2), (200, 50, 0), (200, 50, 3)]
)
def test_large_systems_solve_like_scipy(n: int, m: int, seed: int) -> None:
    """Sizes the controller never uses but users do: the cold path refines by Bartels–Stewart
    above n = 16 (the Kronecker solve is n⁶: n = 200 once aborted the interpreter allocating
    12.8 GB) and scales the sign iteration by log|det| (the determinant of the 400×400
    Hamiltonian overflows; that had been reported as "not stabilisable"). Measured: residuals
    4.3e-13 to 1.3e-12, SciPy's 4.5e-13 to 8.6e-13 (at most 1.8× theirs; the issue's bound is
    10×); X within 1.0e-12 to 2.3e-12 of SciPy's (bound 1e-11: LAPACK builds differ)."""
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n)) / np.sqrt(n)
    b = rng.standard_normal((n, m)) / np.sqrt(n)
    q = np.diag(np.logspace(-4, 4, n))
    r = np.eye(m)
    ours = helistate.care(a, b, q, r)
    ref = solve_continuous_are(a, b, q, r)
    assert residual(a, b, q, r, ours.x) <= 10 * residual(a, b, q, r, ref)
    assert np.linalg.norm(ours.x - ref) / np.linalg.norm(ref) < 1e-11
    assert np.all(np.linalg.eigvals(a - b @ ours.k).real < 0)


def test_non_symmetric_weights_are_refused() -> None:
    a = -np.eye(2)
    b = np.array([[0.0], [1.0]])
    q = np.array([[1.0, 0.5], [0.0, 1.0]])
    with pytest.raises(ValueError, match="Q must be symmetric"):
        helistate.care(a, b, q, np.eye(1))
    b2 = np.eye(2)
    with pytest.raises(ValueError, match="R must be symmetric"):
        helistate.care(a, b2, np.eye(2), np.array([[1.0, 0.3], [0.0, 1.0]]))
    # Round-off asymmetry of a computed CᵀC is accepted.
    c = np.random.default_rng(0).normal(size=(2, 2))
    q_computed = c.T @ c
    q_computed[0, 1] *= 1 + 1e-15
    helistate.care(a, b, q_computed + np.eye(2), np.eye(1))
