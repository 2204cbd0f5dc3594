"""``Scenario``: one closed-loop experiment — vehicle, commands, timing, sensors, estimator.

The schema is the native simulator's (``helistate_sim::closed_loop::ScenarioFile``): it
supplies every default here, validates every value (errors name the field and the allowed
range), and reads and writes the TOML form, in which every key is the attribute path of the
Python object::

    vehicle = "a109"            # "a109", "xcell" or a helicopter parameter TOML path
    duration = 15.0             # s
    dynamics_step = 0.005       # s (RK4)
    control_rate = 50.0         # Hz (SDRE)

    [controller]                # SDRE design (see ControllerSpec)
    factorisation = "frozen_jacobian"   # or "secant", "hover_lqr"
    max_attitude = 0.0873       # Bryson maxima, SI
    ...

    [command]                   # angles in degrees (keys ending _deg), the rest SI
    phi_deg = -30.0
    theta_deg = 20.0
    psi_deg = 0.0
    height = 0.0                # m above the start
    rate_limit_deg_s = 10.0     # shaping of the attitude commands
    start = 1.0                 # s

    [sensors.imu]               # gyro densities in rad/s/√Hz and rad/s²/√Hz, bias in rad/s
    rate = 100.0
    gyro_rate_noise_density = 0.000157
    ...
    accel_range = 78.45         # m/s² (±8 g): readings beyond clip, flagged; 0: no limit
    [sensors.imu.vibration]     # rotor harmonics from the vehicle's rotor speeds (none here)
    accel_main_1p = [0.0, 0.0, 5.0]     # m/s² per body axis at main-rotor 1/rev
    accel_main_np = [0.0, 0.0, 10.0]    # at N/rev (N blades); accel_tail_1p, gyro_* alike
    anti_alias_cutoff = 0.0     # Hz, second-order low-pass before sampling; 0: none
    [sensors.compass]           # also [sensors.inclinometer]; sigma and bias in rad
    rate = 10.0
    sigma = 0.01
    bias = 0.0
    latency = 0.0               # s, unmodelled: samples read the truth this long ago
    [sensors.compass.faults]
    dropouts = [[4.0, 6.0]]     # windows [start, end) without samples [s]
    outlier_probability = 0.0
    outlier_sigmas = 0.0        # outlier size in noise standard deviations
    [sensors.gps]               # sigma, vertical_sigma, bias [m]
    ...
    [sensors.baro]              # none unless rate > 0 (see BaroSpec)
    rate = 20.0                 # Hz
    sigma = 0.3                 # m; offset, drift_rate, bias_random_walk, ground effect
    [estimator]                 # an EstimatorConfig table (default: EstimatorConfig.paper())

Keys a file leaves out keep :meth:`Scenario.paper`'s values for its vehicle; unknown keys
are an error naming them. ``tests/test_closed_loop.py`` checks that these classes' fields are
exactly the schema's.
"""

from __future__ import annotations

import dataclasses
import os
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from helistate import _native
from helistate._io import atomic_text, read_config_text
from helistate.config import EstimatorConfig

#: The default scenario on the A109 (the paper's, with physical inclinometers), from the native
#: simulator: the source of every default.
_PAPER: dict[str, Any] = _native.scenario_defaults("a109")
_INCLINOMETER: dict[str, Any] = _PAPER["sensors"]["inclinometer"]
_SENSORS: dict[str, Any] = _PAPER["sensors"]
_IMU, _COMPASS, _GPS = _SENSORS["imu"], _SENSORS["compass"], _SENSORS["gps"]
_FAULTS, _COMMAND, _CONTROLLER = _GPS["faults"], _PAPER["command"], _PAPER["controller"]
_BARO: dict[str, Any] = _SENSORS["baro"]


def _t(v: Any) -> Any:
    """Lists (from the native side) as tuples, recursively: the dataclasses are frozen."""
    return tuple(_t(x) for x in v) if isinstance(v, list | tuple) else v


@dataclass(frozen=True)
class Faults:
    """Dropout windows ``[start, end)`` [s] and outliers (probability per sample, size in
    standard deviations of the sensor's noise, random sign)."""

    dropouts: tuple[tuple[float, float], ...] = _t(_FAULTS["dropouts"])
    outlier_probability: float = _FAULTS["outlier_probability"]
    outlier_sigmas: float = _FAULTS["outlier_sigmas"]


_VIBRATION = _IMU["vibration"]


@dataclass(frozen=True)
class VibrationSpec:
    """Rotor vibration on the IMU (none by default): amplitudes per body axis of the specific
    force [m/s²] and the rates [rad/s] at main-rotor 1/rev, N/rev (N blades) and tail-rotor
    1/rev, from the vehicle's rotor speeds; broadband densities [m/s²/√Hz], [rad/s/√Hz]; the
    IMU's anti-alias low-pass cut-off [Hz] (second order; 0: none, so that lines above half
    the IMU rate alias, as they do on a real IMU without one)."""

    accel_main_1p: tuple[float, float, float] = _t(_VIBRATION["accel_main_1p"])
    accel_main_np: tuple[float, float, float] = _t(_VIBRATION["accel_main_np"])
    accel_tail_1p: tuple[float, float, float] = _t(_VIBRATION["accel_tail_1p"])
    gyro_main_1p: tuple[float, float, float] = _t(_VIBRATION["gyro_main_1p"])
    gyro_main_np: tuple[float, float, float] = _t(_VIBRATION["gyro_main_np"])
    gyro_tail_1p: tuple[float, float, float] = _t(_VIBRATION["gyro_tail_1p"])
    accel_broadband_density: float = _VIBRATION["accel_broadband_density"]
    gyro_broadband_density: float = _VIBRATION["gyro_broadband_density"]
    anti_alias_cutoff: float = _VIBRATION["anti_alias_cutoff"]


@dataclass(frozen=True)
class ImuSpec:
    """Three gyros and three accelerometers sampled together; readings beyond ``gyro_range``
    [rad/s] or ``accel_range`` [m/s²] clip per axis (0: no limit; ``SimResult.imu_clipped``
    says where)."""

    rate: float = _IMU["rate"]
    gyro_rate_noise_density: float = _IMU["gyro_rate_noise_density"]
    gyro_rate_random_walk_density: float = _IMU["gyro_rate_random_walk_density"]
    gyro_bias: tuple[float, float, float] = _t(_IMU["gyro_bias"])
    accel_noise_density: float = _IMU["accel_noise_density"]
    accel_bias: tuple[float, float, float] = _t(_IMU["accel_bias"])
    gyro_range: float = _IMU["gyro_range"]
    accel_range: float = _IMU["accel_range"]
    vibration: VibrationSpec = VibrationSpec()


@dataclass(frozen=True)
class AidingSpec:
    """The compass or the two inclinometers: rate [Hz], noise and bias [rad], unmodelled
    latency [s] (each sample reads the truth this long before its time stamp; a whole number
    of IMU periods), faults. Inclinometers only: ``model``, what they sense ("gravity", the
    paper's ideal sensor; "specific_force", a physical one that reads the tilt of the specific
    force, level in a coordinated turn) and ``lag``, its first-order lag [s]."""

    rate: float = _COMPASS["rate"]
    sigma: float = _COMPASS["sigma"]
    bias: float = _COMPASS["bias"]
    latency: float = _COMPASS["latency"]
    faults: Faults = Faults()
    model: Literal["gravity", "specific_force"] = _COMPASS["model"]
    lag: float = _COMPASS["lag"]


@dataclass(frozen=True)
class GpsSpec:
    """GPS position: rate [Hz], horizontal and vertical noise [m], NED bias [m], unmodelled
    latency [s] (as :class:`AidingSpec`), faults."""

    rate: float = _GPS["rate"]
    sigma: float = _GPS["sigma"]
    vertical_sigma: float = _GPS["vertical_sigma"]
    bias: tuple[float, float, float] = _t(_GPS["bias"])
    latency: float = _GPS["latency"]
    faults: Faults = Faults()


@dataclass(frozen=True)
class BaroSpec:
    """A barometer (none unless ``rate`` > 0 [Hz]): white noise ``sigma`` [m], its zero
    ``offset`` [m] below the start, ``drift_rate`` [m/s] as it warms, ``bias_random_walk``
    [m/√s], and the rotor downwash near the ground, which makes it read ``ground_effect`` [m]
    low at the ground, nothing from ``ground_effect_height`` [m] up (about a rotor diameter),
    the start ``ground_clearance`` [m] above the ground."""

    rate: float = _BARO["rate"]
    sigma: float = _BARO["sigma"]
    offset: float = _BARO["offset"]
    drift_rate: float = _BARO["drift_rate"]
    bias_random_walk: float = _BARO["bias_random_walk"]
    ground_effect: float = _BARO["ground_effect"]
    ground_effect_height: float = _BARO["ground_effect_height"]
    ground_clearance: float = _BARO["ground_clearance"]


@dataclass(frozen=True)
class SensorSuite:
    """The simulated sensors. The defaults are the paper's values, with a gyro bias of
    [0.5, −0.3, 0.2] °/s inside the filter's ±1 °/s prior, and physical inclinometers (the
    tilt of the specific force through a 0.05 s lag; :meth:`Scenario.paper` has the paper's
    ideal ones)."""

    imu: ImuSpec = ImuSpec()
    compass: AidingSpec = AidingSpec()
    inclinometer: AidingSpec = AidingSpec(model=_INCLINOMETER["model"], lag=_INCLINOMETER["lag"])
    gps: GpsSpec = GpsSpec()
    baro: BaroSpec = BaroSpec()


@dataclass(frozen=True)
class Command:
    """Commanded attitude [deg] and height [m], reached from the hover trim through a rate
    limit [deg/s] starting at ``start`` [s]."""

    phi_deg: float = _COMMAND["phi_deg"]
    theta_deg: float = _COMMAND["theta_deg"]
    psi_deg: float = _COMMAND["psi_deg"]
    height: float = _COMMAND["height"]
    rate_limit_deg_s: float = _COMMAND["rate_limit_deg_s"]
    start: float = _COMMAND["start"]


@dataclass(frozen=True)
class ControllerSpec:
    """The SDRE controller's design: how ``A(x)`` is formed (``"frozen_jacobian"``, the
    Jacobian at the current state; ``"secant"``, the exact secant about the frame's reference
    by 3-point Gauss quadrature, about 2.5× the cost; or ``"hover_lqr"``, the fixed-gain
    regulator of the hover trim, as a baseline), the Bryson maxima that set its weights,
    ``Q_ii = 1/max²``, ``R_jj = 1/max²`` (SI: m/s, rad/s, rad, m, rad·s, m·s), how many
    control frames each Riccati solve serves (``gain_period``) and the relative residual it
    is solved to (``riccati_tolerance``)."""

    factorisation: str = _CONTROLLER["factorisation"]
    max_vertical_speed: float = _CONTROLLER["max_vertical_speed"]
    max_rate: float = _CONTROLLER["max_rate"]
    max_attitude: float = _CONTROLLER["max_attitude"]
    max_height: float = _CONTROLLER["max_height"]
    max_attitude_integral: float = _CONTROLLER["max_attitude_integral"]
    max_height_integral: float = _CONTROLLER["max_height_integral"]
    max_collective: float = _CONTROLLER["max_collective"]
    max_cyclic: float = _CONTROLLER["max_cyclic"]
    max_tail_collective: float = _CONTROLLER["max_tail_collective"]
    gain_period: int = _CONTROLLER["gain_period"]
    riccati_tolerance: float = _CONTROLLER["riccati_tolerance"]


@dataclass(frozen=True)
class Scenario:
    """A closed-loop experiment. ``Scenario.paper()`` is the paper's; the defaults are its
    values with physical inclinometers, which sense the specific force (a scenario file keeps
    them for every key it does not give)."""

    vehicle: str = _PAPER["vehicle"]
    duration: float = _PAPER["duration"]
    dynamics_step: float = _PAPER["dynamics_step"]
    control_rate: float = _PAPER["control_rate"]
    controller: ControllerSpec = ControllerSpec()
    command: Command = Command()
    sensors: SensorSuite = SensorSuite()
    estimator: EstimatorConfig = field(
        default_factory=lambda: EstimatorConfig.from_dict(_PAPER["estimator"])
    )

    def __post_init__(self) -> None:
        _native.validate_scenario(self.to_dict())

    @classmethod
    def paper(cls, vehicle: str = "a109") -> Scenario:
        """The paper's experiment: commands θ = 20°, φ = −30°, ψ = 0, h = 0 (rate-limited at
        10 °/s from t = 1 s), the paper's sensor values (IMU 100 Hz, compass and inclinometers
        10 Hz, GPS 5 Hz), SDRE at 50 Hz. 15 s on the A109 (10 s on the X-Cell) keeps the
        advance ratio below 0.25, inside the rotor model's validity. Its inclinometers are the
        paper's ideal ones (roll and pitch themselves), unlike every other scenario's."""
        return _build(cls, _native.paper_scenario(vehicle))

    def replace(self, **changes: Any) -> Scenario:
        """A copy with ``changes`` (validated)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The nested dict of the schema (the TOML form's tables), as the native side reads it."""
        return dataclasses.asdict(self)

    def to_toml(self, path: str | os.PathLike[str]) -> None:
        """Writes the scenario so that :meth:`from_toml` reads it back exactly."""
        text = _native.scenario_to_toml(self.to_dict())
        header = "# helistate closed-loop scenario (SI units; command angles in degrees)\n"
        with atomic_text(path) as f:
            f.write(header + text)

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Scenario:
        """Reads a scenario; keys not given keep :meth:`paper`'s values for its vehicle. A
        vehicle parameter file named in it is found beside it."""
        p = Path(path)
        text = read_config_text(p)
        return _build(cls, _native.scenario_from_toml(text, str(path), p.parent))

    @classmethod
    def from_dict(cls, doc: dict[str, Any]) -> Scenario:
        """From a (possibly partial) nested dict of the TOML form."""
        return _build(cls, _native.complete_scenario(doc))


_T = typing.TypeVar("_T")


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    # Resolving the annotations compiles them each time: a campaign builds thousands.
    if cls not in _HINTS:
        _HINTS[cls] = typing.get_type_hints(cls)
    return _HINTS[cls]


def _build(cls: type[_T], doc: dict[str, Any]) -> _T:
    """The dataclass ``cls`` from a complete schema dict, nested dataclasses included."""
    hints = _hints(cls)
    kw: dict[str, Any] = {}
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        v, t = doc[f.name], hints[f.name]
        kw[f.name] = _build(t, v) if isinstance(t, type) and dataclasses.is_dataclass(t) else _t(v)
    return cls(**kw)
