//! # helistate-core
//!
//! Model-free state estimation for unmanned helicopters (and any drone): two error-state
//! (indirect) Kalman filters that never see a vehicle model.
//!
//! * [`attitude`]: unit quaternion and gyro bias from three gyros, corrected by a compass and
//!   two inclinometers.
//! * [`position`]: position and velocity from three accelerometers rotated with the estimated
//!   attitude, corrected by GPS.
//! * [`coupled`]: the two in one 15-state filter (attitude, velocity, position, both biases),
//!   beside the paper's cascade.
//!
//! `#![no_std]` and heap-free: every matrix is fixed-size (nalgebra), every function returns
//! a [`Result`](error::Result) instead of panicking on bad input. Generic over the scalar
//! ([`scalar::Real`]): `f64` by default, `f32` for a single-precision FPU (docs/EMBEDDED.md).
//! Conventions (frames, quaternions, units, time) are those of docs/DESIGN.md §3.
#![no_std]
#![warn(missing_docs)]

pub mod accel;
pub mod attitude;
pub mod baro;
mod block;
pub mod chi2;
pub mod coupled;
pub mod error;
pub mod gyro;
pub mod integrator;
pub mod kalman;
pub mod navigator;
pub mod paper;
pub mod position;
pub mod rotation;
pub mod scalar;
pub mod sincosf;
pub mod steady_state;
pub mod tilt;
pub mod vibration;

pub use attitude::{AttitudeConfig, AttitudeFilter};
pub use coupled::CoupledFilter;
pub use error::{Error, ErrorKind, Result};
pub use navigator::{Navigator, NavigatorConfig, Scalar, Structure};
pub use position::{PositionConfig, PositionFilter};
pub use scalar::Real;
