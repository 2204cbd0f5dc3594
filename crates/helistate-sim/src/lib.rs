//! # helistate-sim
//!
//! The simulation testbed around the estimator: analytic trajectories, sensor models and
//! synthetic recordings; the helicopter model, the Riccati solver, the SDRE controller and the
//! closed-loop runner. It depends on `helistate-core`; the core never depends on it.
#![warn(missing_docs)]

pub mod care;
mod care_fixed;
pub mod closed_loop;
pub mod error;
pub mod heli;
pub mod kinematic;
pub mod sdre;
pub mod sensors;
pub mod synthetic;
pub mod vibration;

pub use error::{Error, FieldError};
pub use helistate_core::paper::GRAVITY_NED;
