"""Type stubs of the Rust extension module (crates/helistate-py). Keep in sync: checked by
``python -m mypy.stubtest helistate._native`` in the test command."""

from typing import Any, final

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "AttitudeFilter",
    "__version__",
    "chi2_quantile",
    "run_attitude",
    "synthetic_attitude",
    "validate_attitude_config",
]

__version__: str

@final
class AttitudeFilter:
    def __new__(
        cls,
        config: dict[str, Any] | None = None,
        q0: tuple[float, float, float, float] | None = None,
        p0: NDArray[np.float64] | None = None,
        t0: float = 0.0,
    ) -> AttitudeFilter: ...
    def propagate(self, t: float, gyro: tuple[float, float, float]) -> None: ...
    def update_inclinometers(self, t: float, roll: float, pitch: float) -> str: ...
    def update_roll(self, t: float, roll: float) -> str: ...
    def update_pitch(self, t: float, pitch: float) -> str: ...
    def update_compass(self, t: float, yaw: float) -> str: ...
    @property
    def initialised(self) -> bool: ...
    @property
    def time(self) -> float | None: ...
    @property
    def quaternion(self) -> NDArray[np.float64] | None: ...
    @property
    def euler(self) -> NDArray[np.float64] | None: ...
    @property
    def gyro_bias(self) -> NDArray[np.float64] | None: ...
    @property
    def covariance(self) -> NDArray[np.float64]: ...
    @property
    def last_nis(self) -> float: ...
    @property
    def last_outcome(self) -> str: ...
    @property
    def last_innovation(self) -> NDArray[np.float64]: ...
    @property
    def counters(self) -> dict[str, dict[str, int]]: ...

def run_attitude(
    gyro_t: NDArray[np.float64],
    gyro: NDArray[np.float64],
    inclinometer_t: NDArray[np.float64],
    inclinometer: NDArray[np.float64],
    compass_t: NDArray[np.float64],
    compass: NDArray[np.float64],
    config: dict[str, Any] | None = None,
    full_covariance: bool = False,
) -> dict[str, Any]: ...
def synthetic_attitude(
    seed: int = 0,
    duration: float | None = None,
    gyro_rate: float | None = None,
    inclinometer_rate: float | None = None,
    compass_rate: float | None = None,
    rate_noise_density: float | None = None,
    rate_random_walk_density: float | None = None,
    inclinometer_sigma: float | None = None,
    compass_sigma: float | None = None,
    initial_bias: tuple[float, float, float] | None = None,
    initial_bias_sigma: float | None = None,
) -> dict[str, Any]: ...
def validate_attitude_config(config: dict[str, Any] | None = None) -> None: ...
def chi2_quantile(p: float, dof: float) -> float: ...
