"""helistate: model-free state estimation for unmanned helicopters, with a simulation testbed.

The estimator (two error-state Kalman filters) runs in Rust; this package is its typed
Python face. Conventions: SI units, NED inertial frame, FRD body frame, Hamilton quaternions
stored scalar-last ``[x, y, z, w]`` (body → NED), 3-2-1 Euler angles.
"""

from helistate._native import __version__
from helistate.attitude import AidingResult, AttitudeEstimate, AttitudeFilter, estimate_attitude
from helistate.config import EstimatorConfig
from helistate.synthetic import SyntheticAttitude, synthetic_attitude

__all__ = [
    "AidingResult",
    "AttitudeEstimate",
    "AttitudeFilter",
    "EstimatorConfig",
    "SyntheticAttitude",
    "__version__",
    "estimate_attitude",
    "synthetic_attitude",
]
