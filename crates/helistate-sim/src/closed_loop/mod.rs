//! Closed-loop experiments: the helicopter, its sensor suite, the Navigator and the SDRE
//! controller in one call, with the controller's state taken from the truth, the raw sensors,
//! dead reckoning or the filters.

pub mod record;
pub mod runner;
pub mod scenario;
pub mod suite;

pub use record::{Estimates, Record, SensorRecord};
pub use runner::{Feedback, SimError, SimOutput, simulate};
pub use scenario::{
    BUILTIN_VEHICLES, CommandFile, CommandSpec, PHYSICAL_INCLINOMETER_LAG, Scenario, ScenarioFile,
};
pub use suite::{AidingSpec, Faults, GpsSpec, ImuSpec, SensorSuite};
