//! The biped on its treadmill (docs/model.md §0–§4, §7, §8, §9): schedules,
//! the stance phase, one step and one stride, the gait metrics, and the
//! steady gait. Nothing here knows about learning, files or sweeps.

pub mod exo;
pub mod gait;
pub mod ode;
pub mod params;
pub mod schedule;
pub mod setpoints;
pub mod stance;
pub mod steady;
pub mod step;
pub mod switches;

pub use exo::{Exoskeleton, PeriodicExo};
pub use gait::{StrideGait, asymmetries};
pub use params::{Body, Controller, Gains, Objective, Physics, WalkerParams};
pub use schedule::{Belt, Phase, Schedule, ScheduleError, TAU};
pub use setpoints::{INITIAL_SET_POINTS, SetPoints, StepSetPoints, StrideSetPoints};
pub use stance::FallKind;
pub use step::{MidstanceState, StepFall, StepOutcome, StrideFall, StrideOutcome, Walker};
pub use switches::{PhaseSwitches, SwitchWindow};
