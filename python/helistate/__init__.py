"""helistate: model-free state estimation for unmanned helicopters, with a simulation testbed.

The estimator (two error-state Kalman filters) runs in Rust; this package is its typed
Python face. Conventions: SI units, NED inertial frame, FRD body frame, Hamilton quaternions
stored scalar-last ``[x, y, z, w]`` (body → NED), 3-2-1 Euler angles.
"""

from helistate._native import __version__
from helistate.attitude import AttitudeFilter, estimate_attitude
from helistate.config import EstimatorConfig
from helistate.control import CareSolution, care
from helistate.estimate import AidingResult, Estimate, Resets, estimate
from helistate.helicopter import Helicopter
from helistate.io import read_log, read_sensor_log
from helistate.navigator import Navigator, PositionFilter
from helistate.replay import ReplayResult, replay
from helistate.scenario import Scenario
from helistate.sensorlog import SensorLog
from helistate.simulate import SimResult, SimulationError, simulate
from helistate.steady_state import (
    DiscreteSteadyState,
    continuous_position_covariance,
    discrete_position_steady_state,
)
from helistate.synthetic import (
    SyntheticAttitude,
    SyntheticRecording,
    synthetic_attitude,
    synthetic_recording,
)

__all__ = [
    "AidingResult",
    "AttitudeFilter",
    "CareSolution",
    "DiscreteSteadyState",
    "Estimate",
    "EstimatorConfig",
    "Helicopter",
    "Navigator",
    "PositionFilter",
    "ReplayResult",
    "Resets",
    "Scenario",
    "SensorLog",
    "SimResult",
    "SimulationError",
    "SyntheticAttitude",
    "SyntheticRecording",
    "__version__",
    "care",
    "continuous_position_covariance",
    "discrete_position_steady_state",
    "estimate",
    "estimate_attitude",
    "read_log",
    "read_sensor_log",
    "replay",
    "simulate",
    "synthetic_attitude",
    "synthetic_recording",
]
