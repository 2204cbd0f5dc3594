//! # helistate-sim
//!
//! The simulation testbed around the estimator: analytic trajectories, sensor models and
//! synthetic recordings; the helicopter model, the Riccati solver, the SDRE controller and the
//! closed-loop runner. It depends on `helistate-core`; the core never depends on it.
#![warn(missing_docs)]

pub mod care;
pub mod closed_loop;
pub mod heli;
pub mod kinematic;
pub mod sdre;
pub mod sensors;
pub mod synthetic;

use nalgebra::Vector3;

/// Gravity in NED [m/s²] (DESIGN §2; standard gravity, ISO 80000-3).
pub const GRAVITY_NED: Vector3<f64> = Vector3::new(0.0, 0.0, 9.806_65);
