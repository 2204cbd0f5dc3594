"""The same two error-state filters written the way a user would without helistate:
FilterPy's ``KalmanFilter`` for the covariance algebra and NumPy for everything else, one
Python iteration per sample. Used as the speed baseline of the benchmarks and, in the tests,
as an independent implementation to compare the Rust filters with: the position filter both
as the paper's decoupled one (``attitude_coupling_time = 0``) and with the attitude-coupling
states (``CoupledPositionReference``, written from ``docs``' equations of
``helistate_core::accel``)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from filterpy.kalman import KalmanFilter
from numpy.typing import NDArray

Array = NDArray[np.float64]


def skew(a: Array) -> Array:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def qmul(a: Array, b: Array) -> Array:
    av, aw, bv, bw = a[:3], a[3], b[:3], b[3]
    return np.concatenate([aw * bv + bw * av + np.cross(av, bv), [aw * bw - av @ bv]])


def qexp(v: Array) -> Array:
    n = float(np.linalg.norm(v))
    if n < 1e-12:
        return np.array([0.5 * v[0], 0.5 * v[1], 0.5 * v[2], 1.0])
    return np.concatenate([math.sin(0.5 * n) / n * v, [math.cos(0.5 * n)]])


def from_euler(r: float, p: float, y: float) -> Array:
    cr, sr = math.cos(r / 2), math.sin(r / 2)
    cp, sp = math.cos(p / 2), math.sin(p / 2)
    cy, sy = math.cos(y / 2), math.sin(y / 2)
    return np.array(
        [
            cy * cp * sr - sy * sp * cr,
            cy * sp * cr + sy * cp * sr,
            sy * cp * cr - cy * sp * sr,
            cy * cp * cr + sy * sp * sr,
        ]
    )


def to_euler(q: Array) -> Array:
    x, y, z, w = q
    return np.array(
        [
            math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
            math.asin(max(-1.0, min(1.0, 2 * (w * y - x * z)))),
            math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)),
        ]
    )


def wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def transition(sr: float, sw: float, w: Array, dt: float) -> tuple[Array, Array]:
    """Φ and Q_d of [δθ, δb] (Trawny & Roumeliotis 2005, eqs. 187, 198–201)."""
    k = skew(w)
    k2 = k @ k
    n = float(np.linalg.norm(w))
    x = n * dt
    i3 = np.eye(3)
    if x < 0.05:  # two terms of each series; the direct quotients cancel here
        x2 = x * x
        c1 = dt * (1 - x2 / 6)
        c2 = dt**2 * (1 / 2 - x2 / 24)
        c3 = dt**3 * (1 / 6 - x2 / 120)
        c4 = dt**4 * (1 / 24 - x2 / 720)
        c5 = dt**5 * (1 / 60 - x2 / 2520)
    else:
        c1 = math.sin(x) / n
        c2 = (1 - math.cos(x)) / n**2
        c3 = (x - math.sin(x)) / n**3
        c4 = (x * x / 2 + math.cos(x) - 1) / n**4
        c5 = (x**3 / 3 + 2 * math.sin(x) - 2 * x) / n**5
    phi = np.eye(6)
    phi[:3, :3] = i3 - c1 * k + c2 * k2
    phi[:3, 3:] = -dt * i3 + c2 * k - c3 * k2
    q = np.zeros((6, 6))
    q[:3, :3] = (sr**2 * dt + sw**2 * dt**3 / 3) * i3 + sw**2 * c5 * k2
    q12 = sw**2 * (-(dt**2) / 2 * i3 + c3 * k - c4 * k2)
    q[:3, 3:] = q12
    q[3:, :3] = q12.T
    q[3:, 3:] = sw**2 * dt * i3
    return phi, q


def euler_jacobian(r: float, p: float) -> Array:
    sr, cr, sp, cp = math.sin(r), math.cos(r), math.sin(p), math.cos(p)
    return np.array(
        [[1, sr * sp / cp, cr * sp / cp], [0, cr, -sr], [0, sr / cp, cr / cp]], dtype=float
    )


class PositionReference:
    """Paper eqs. 1–5 on three axes: nominal r, u from R(q) f + g, FilterPy for [δr, δu]."""

    def __init__(self, sa: float, gps_sigma: float, v0_sigma: float, gate_3: float) -> None:
        self.kf = KalmanFilter(dim_x=6, dim_z=3)
        self.sa, self.sigma, self.v0_sigma, self.gate = sa, gps_sigma, v0_sigma, gate_3
        self.r: Array | None = None
        self.u = np.zeros(3)
        self.a_prev: Array | None = None
        self.t_prev = 0.0
        self.kf.H = np.hstack([np.eye(3), np.zeros((3, 3))])
        self.kf.R = gps_sigma**2 * np.eye(3)

    def accel(self, t: float, f: Array, q: Array) -> None:
        a = _rotate(q, f) + np.array([0.0, 0.0, 9.80665])
        if self.r is not None:
            a0 = a if self.a_prev is None else self.a_prev
            dt = t - self.t_prev
            self.r = self.r + self.u * dt + (2 * a0 + a) * dt * dt / 6
            self.u = self.u + (a0 + a) * dt / 2
            i3 = np.eye(3)
            self.kf.F = np.block([[i3, dt * i3], [0 * i3, i3]])
            s2 = self.sa**2
            self.kf.Q = s2 * np.block([[dt**3 / 3 * i3, dt**2 / 2 * i3], [dt**2 / 2 * i3, dt * i3]])
            self.kf.predict()
        self.a_prev, self.t_prev = a, t

    def gps(self, t: float, z: Array) -> None:
        if self.r is None:
            self.r = z.copy()
            self.kf.P = np.diag([self.sigma**2] * 3 + [self.v0_sigma**2] * 3)
            self.t_prev = t
            return
        y = z - self.r
        s = self.kf.P[:3, :3] + self.kf.R
        if float(y @ np.linalg.solve(s, y)) > self.gate:
            return
        self.kf.x = np.zeros((self.kf.dim_x, 1))
        self.kf.update(y.reshape(-1, 1))
        self.inject(self.kf.x.ravel())

    def inject(self, dx: Array) -> None:
        assert self.r is not None
        self.r = self.r + dx[:3]
        self.u = self.u + dx[3:6]


class CoupledPositionReference(PositionReference):
    """The position filter with the attitude-coupling states ``δc`` (9 states ``[δr, δu,
    δc]``): ``δc`` is the NED acceleration error of the attitude error, ``−R̂[f×]δθ``, as a
    Gauss–Markov process of correlation time ``τ`` and stationary covariance
    ``Σ = G P_θ Gᵀ`` (``G = R̂[f×]``), so its driving density is ``2Σ/τ``.

    Discretisation over ``Δt`` (exact Φ; Q_d to leading order in Δt/τ, as the Rust code):
    ``Φ = [[I, Δt I, φ_rc I], [0, I, φ_uc I], [0, 0, e^{−Δt/τ} I]]`` with
    ``φ_uc = τ(1 − e^{−Δt/τ})``, ``φ_rc = τ(Δt − φ_uc)``; ``Q_d`` adds to the accelerometer
    terms ``W Δt⁵/20, W Δt⁴/8, W Δt³/3`` (rr, ru, uu), ``W Δt³/6, W Δt²/2`` (rc, uc) and
    ``W Δt`` (cc) with ``W = 2Σ/τ``. The nominal adds its estimate ``ĉ``, decaying as
    ``e^{−Δt/τ}``, to the kinematic acceleration at both ends of each step. The ``f`` of
    ``G`` is the specific force low-passed (first order, forward Euler, from the first sample)
    at ``cutoff`` Hz, so that vibration peaks do not inflate ``Σ``."""

    def __init__(
        self,
        sa: float,
        gps_sigma: float,
        v0_sigma: float,
        gate_3: float,
        tau: float,
        c0: float,
        cutoff: float,
    ) -> None:
        super().__init__(sa, gps_sigma, v0_sigma, gate_3)
        self.tau, self.c0_sigma = tau, c0
        self.force_tau = 1.0 / (2.0 * math.pi * cutoff)
        self.f_mean: Array | None = None
        self.f_t = 0.0
        self.kf = KalmanFilter(dim_x=9, dim_z=3)
        self.kf.H = np.hstack([np.eye(3), np.zeros((3, 6))])
        self.kf.R = gps_sigma**2 * np.eye(3)
        self.c = np.zeros(3)

    def accel_coupled(self, t: float, f: Array, q: Array, p_theta: Array) -> None:
        a = _rotate(q, f) + np.array([0.0, 0.0, 9.80665])
        if self.f_mean is None:
            self.f_mean = np.array(f, dtype=float)
        else:
            w = min(max((t - self.f_t) / self.force_tau, 0.0), 1.0)
            self.f_mean = self.f_mean + (f - self.f_mean) * w
        self.f_t = t
        if self.r is not None:
            a0 = a if self.a_prev is None else self.a_prev
            dt = t - self.t_prev
            decay = math.exp(-dt / self.tau)
            c0, c1 = self.c, self.c * decay
            self.r = self.r + self.u * dt + (2 * (a0 + c0) + (a + c1)) * dt * dt / 6
            self.u = self.u + ((a0 + c0) + (a + c1)) * dt / 2
            self.c = c1
            r_mat = np.column_stack([_rotate(q, e) for e in np.eye(3)])
            g = r_mat @ skew(self.f_mean)
            w = 2.0 * (g @ p_theta @ g.T) / self.tau
            i3 = np.eye(3)
            phi_uc = self.tau * (1.0 - decay)
            phi_rc = self.tau * (dt - phi_uc)
            self.kf.F = np.block(
                [
                    [i3, dt * i3, phi_rc * i3],
                    [0 * i3, i3, phi_uc * i3],
                    [0 * i3, 0 * i3, decay * i3],
                ]
            )
            s2 = self.sa**2
            q_a = s2 * np.block([[dt**3 / 3 * i3, dt**2 / 2 * i3], [dt**2 / 2 * i3, dt * i3]])
            qd = np.zeros((9, 9))
            qd[:6, :6] = q_a
            qd[:3, :3] += w * dt**5 / 20
            qd[:3, 3:6] += w * dt**4 / 8
            qd[3:6, :3] += w * dt**4 / 8
            qd[3:6, 3:6] += w * dt**3 / 3
            qd[:3, 6:] += w * dt**3 / 6
            qd[6:, :3] += w.T * dt**3 / 6
            qd[3:6, 6:] += w * dt**2 / 2
            qd[6:, 3:6] += w.T * dt**2 / 2
            qd[6:, 6:] += w * dt
            self.kf.Q = qd
            self.kf.predict()
        self.a_prev, self.t_prev = a, t

    def gps(self, t: float, z: Array) -> None:
        if self.r is None:
            super().gps(t, z)
            self.kf.P = np.diag(
                [self.sigma**2] * 3 + [self.v0_sigma**2] * 3 + [self.c0_sigma**2] * 3
            )
            return
        super().gps(t, z)

    def inject(self, dx: Array) -> None:
        super().inject(dx)
        self.c = self.c + dx[6:]


def _rotate(q: Array, v: Array) -> Array:
    qv, w = q[:3], q[3]
    t = 2.0 * np.cross(qv, v)
    return v + w * t + np.cross(qv, t)


def gates(cfg: object) -> tuple[float, float, float]:
    """χ² gate thresholds for 1, 2 and 3 dof at the configuration's probability (helistate's
    own quantile function, so both implementations gate identically)."""
    import helistate

    p = cfg.gate_probability
    q = helistate._native.chi2_quantile
    return (q(p, 1.0), q(p, 2.0), q(p, 3.0))


def run_attitude(rec: Any, cfg: Any, on_step: object = None) -> Array:
    """The attitude filter over a synthetic recording, with ``cfg``'s noise values."""
    g = gates(cfg)
    return run(
        rec.gyro_t, rec.gyro, rec.inclinometer_t, rec.inclinometer, rec.compass_t, rec.compass,
        cfg.gyro_rate_noise_density, cfg.gyro_rate_random_walk_density,
        cfg.inclinometer_sigma, cfg.compass_sigma, cfg.initial_bias_sigma,
        g[0], g[1], on_step,
    )  # fmt: skip


def run_navigation(rec: Any, cfg: Any, gates: tuple[float, float, float]) -> tuple[Array, Array]:
    """Both filters over a synthetic recording (aiding on the IMU grid); returns quaternions
    and positions at every gyro sample (positions NaN before the first fix). The position
    filter is the coupled one when ``cfg.attitude_coupling_time > 0``."""
    tau = cfg.attitude_coupling_time
    pos: PositionReference
    if tau > 0:
        # The coupling block starts with the variance of the filter's 7th–9th states' prior.
        pos = CoupledPositionReference(
            cfg.accel_noise_density,
            cfg.gps_sigma,
            cfg.initial_velocity_sigma,
            gates[2],
            tau,
            cfg.initial_accel_bias_sigma,
            cfg.vibration_cutoff,
        )
    else:
        pos = PositionReference(
            cfg.accel_noise_density,
            cfg.gps_sigma,
            cfg.initial_velocity_sigma,
            gates[2],
        )
    out = np.full((len(rec.gyro_t), 3), np.nan)
    g = 0
    q_imu = np.array([0.0, 0.0, 0.0, 1.0])

    def step(k: int, t: float, q: Array, phase: str, p_theta: Array) -> None:
        nonlocal g, q_imu
        if phase == "aiding" and pos.a_prev is not None:
            # The held acceleration was rotated with the attitude before this sample's
            # corrections: it is re-rotated with the corrected one, δR (a − g) + g.
            dq = qmul(q, q_imu * np.array([-1.0, -1.0, -1.0, 1.0]))
            gravity = np.array([0.0, 0.0, 9.80665])
            pos.a_prev = _rotate(dq, pos.a_prev - gravity) + gravity
        if phase == "imu":
            q_imu = q.copy()
            # helistate drops IMU samples older than the attitude filter's initialisation:
            # at t = 0 the IMU sample precedes the first inclinometer and compass samples.
            if k > 0:
                if isinstance(pos, CoupledPositionReference):
                    pos.accel_coupled(t, rec.accel[k], q, p_theta)
                else:
                    pos.accel(t, rec.accel[k], q)
            return
        while g < len(rec.gps_t) and rec.gps_t[g] <= t:
            pos.gps(rec.gps_t[g], rec.gps[g])
            g += 1
        if pos.r is not None:
            out[k] = pos.r

    q = run_attitude(rec, cfg, step)
    return q, out


def run(
    gyro_t: Array,
    gyro: Array,
    incl_t: Array,
    incl: Array,
    comp_t: Array,
    comp: Array,
    sr: float,
    sw: float,
    sigma_incl: float,
    sigma_comp: float,
    bias_sigma: float,
    gate_1: float,
    gate_2: float,
    on_step: object = None,
) -> Array:
    """Quaternions [x, y, z, w] at every gyro sample. Assumes aiding timestamps lie on the gyro
    grid and the first inclinometer and compass samples are at the first gyro time."""
    kf = KalmanFilter(dim_x=6, dim_z=1)
    q = from_euler(incl[0, 0], incl[0, 1], comp[0])
    wi = np.linalg.inv(euler_jacobian(incl[0, 0], incl[0, 1]))
    kf.P = np.zeros((6, 6))
    kf.P[:3, :3] = wi @ np.diag([sigma_incl**2, sigma_incl**2, sigma_comp**2]) @ wi.T
    kf.P[3:, 3:] = bias_sigma**2 * np.eye(3)
    b = np.zeros(3)
    out = np.empty((len(gyro_t), 4))
    i = c = 1
    for k in range(len(gyro_t)):
        if k > 0:
            dt = gyro_t[k] - gyro_t[k - 1]
            w0, w1 = gyro[k - 1] - b, gyro[k] - b
            w_mean = 0.5 * (w0 + w1)
            step = qexp(w_mean * dt) + np.concatenate([dt * dt / 24 * np.cross(w0, w1), [0.0]])
            q = qmul(q, step)
            q /= np.linalg.norm(q)
            kf.F, kf.Q = transition(sr, sw, w_mean, dt)
            kf.predict()
        if on_step is not None:
            on_step(k, gyro_t[k], q, "imu", kf.P[:3, :3])  # type: ignore[operator]
        while i < len(incl_t) and incl_t[i] <= gyro_t[k]:
            q, b = _update(kf, q, b, [0, 1], incl[i], sigma_incl, gate_2)
            i += 1
        while c < len(comp_t) and comp_t[c] <= gyro_t[k]:
            q, b = _update(kf, q, b, [2], np.array([comp[c]]), sigma_comp, gate_1)
            c += 1
        out[k] = q if q[3] >= 0 else -q
        if on_step is not None:
            on_step(k, gyro_t[k], q, "aiding", kf.P[:3, :3])  # type: ignore[operator]
    return out


def _update(
    kf: KalmanFilter, q: Array, b: Array, axes: list[int], z: Array, sigma: float, gate: float
) -> tuple[Array, Array]:
    e = to_euler(q)
    w = euler_jacobian(e[0], e[1])
    h = np.zeros((len(axes), 6))
    h[:, :3] = w[axes]
    y = np.array([wrap(z[j] - e[a]) for j, a in enumerate(axes)])
    r = sigma**2 * np.eye(len(axes))
    s = h @ kf.P @ h.T + r
    if float(y @ np.linalg.solve(s, y)) > gate:
        return q, b
    kf.dim_z = len(axes)
    kf.x = np.zeros((6, 1))
    kf.update(y.reshape(-1, 1), R=r, H=h)  # x = 0, so FilterPy's z − Hx is the innovation
    dx = kf.x.ravel()
    q = qmul(q, qexp(dx[:3]))
    q /= np.linalg.norm(q)
    g = np.eye(6)
    g[:3, :3] -= 0.5 * skew(dx[:3])
    kf.P = g @ kf.P @ g.T
    return q, b + dx[3:]
