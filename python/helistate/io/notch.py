"""A harmonic notch on a log's gyro and accelerometer before the filters (replay's
``--notch HZ[:HARMONICS]``), as ArduPilot's helicopter guide advises for rotor vibration: a
notch at the rotor frequency and its harmonics.

Each notch is SciPy's second-order IIR notch (``scipy.signal.iirnotch``) at the harmonic's
frequency *as sampled* — a harmonic above half the IMU rate is notched at its alias
``|f − k f_s|``, where it sits in the samples — with quality factor ``Q = f/bandwidth``:
ArduPilot's defaults, ``INS_HNTCH_FREQ`` 80 Hz with ``INS_HNTCH_BW`` 40 Hz, give Q = 2, a wide
notch that tolerates a rotor-speed error. The filtering is zero-phase (``filtfilt``): a replay
is offline, and a causal notch's group delay around its frequency would be an uncompensated
lag between the IMU and the aiding.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from scipy import signal

from helistate._arrays import FloatArray
from helistate.io.flightlog import FlightLog

#: Fewest IMU samples notched: ``filtfilt`` pads each end by three filter lengths.
MIN_SAMPLES = 16
#: ArduPilot's default ratio of notch frequency to bandwidth (INS_HNTCH_FREQ / INS_HNTCH_BW).
DEFAULT_Q = 2.0
#: A notch closer than this [Hz] to 0 or to the Nyquist frequency is skipped: there it would
#: take the signal itself (0 Hz is the vehicle's motion).
EDGE = 0.5


@dataclass(frozen=True)
class Notch:
    """``HZ[:HARMONICS]``: the fundamental [Hz] and how many harmonics (1 = only it)."""

    frequency: float
    harmonics: int = 1
    q: float = DEFAULT_Q

    def __post_init__(self) -> None:
        if not (np.isfinite(self.frequency) and self.frequency > 0):
            raise ValueError(
                f"notch frequency: value {self.frequency} is out of range (allowed: > 0 Hz)"
            )
        if not 1 <= self.harmonics <= 16:
            raise ValueError(
                f"notch harmonics: value {self.harmonics} is out of range (allowed: 1 to 16)"
            )
        if not (np.isfinite(self.q) and 0.1 <= self.q <= 100):
            raise ValueError(f"notch q: value {self.q} is out of range (allowed: 0.1 to 100)")

    @classmethod
    def parse(cls, text: str) -> Notch:
        """``"25"`` or ``"25:4"``."""
        head, _, tail = text.partition(":")
        try:
            frequency = float(head)
            harmonics = int(tail) if tail else 1
        except ValueError:
            raise ValueError(f"--notch: {text!r} is not HZ[:HARMONICS] (e.g. 25 or 25:4)") from None
        return cls(frequency, harmonics)

    def sampled(self, rate: float) -> list[float]:
        """The frequencies [Hz] the harmonics have in samples at ``rate``, those too close to
        0 or to the Nyquist frequency left out."""
        out = []
        for k in range(1, self.harmonics + 1):
            f = k * self.frequency
            alias = abs(f - round(f / rate) * rate)
            if EDGE <= alias <= rate / 2 - EDGE:
                out.append(alias)
        return out


def notch_filter(x: FloatArray, rate: float, notch: Notch) -> FloatArray:
    """``x`` (rows are samples at ``rate``) with every harmonic of ``notch`` notched out."""
    y = np.asarray(x, dtype=np.float64)
    for f in notch.sampled(rate):
        b, a = signal.iirnotch(f, notch.q, fs=rate)
        y = signal.filtfilt(b, a, y, axis=0)
    out: FloatArray = y
    return out


def notched(log: FlightLog, notch: Notch) -> FlightLog:
    """``log`` with its gyro and accelerometer notched at the median IMU rate, and a warning
    naming the frequencies used."""
    if len(log.imu_t) < MIN_SAMPLES:
        raise ValueError(f"imu_t: {len(log.imu_t)} samples; the notch needs at least {MIN_SAMPLES}")
    rate = 1.0 / float(np.median(np.diff(log.imu_t)))
    freqs = notch.sampled(rate)
    if not freqs:
        note = (
            f"--notch {notch.frequency:g}:{notch.harmonics}: every harmonic falls within "
            f"{EDGE} Hz of 0 or of the Nyquist frequency at {rate:.1f} Hz; nothing notched"
        )
        return dataclasses.replace(log, warnings=(*log.warnings, note))
    note = (
        f"gyro and accelerometer notched at {', '.join(f'{f:.1f}' for f in freqs)} Hz "
        f"(Q = {notch.q:g}, at the {rate:.1f} Hz IMU rate)"
    )
    return dataclasses.replace(
        log,
        gyro=notch_filter(log.gyro, rate, notch),
        accel=notch_filter(log.accel, rate, notch),
        warnings=(*log.warnings, note),
    )
