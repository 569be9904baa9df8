//! The biped on its treadmill (MODEL.md §0–§4, §7, §9): schedules, the
//! stance phase, one step and one stride. Nothing here knows about learning,
//! files or sweeps.

pub mod exo;
pub mod ode;
pub mod schedule;
pub mod stance;
pub mod steady;
pub mod step;
pub mod switches;

pub use exo::{Exoskeleton, PeriodicExo};
pub use schedule::{Belt, Phase, Schedule, ScheduleError, TAU};
pub use stance::FallKind;
pub use step::{
    Gains, MidstanceState, StepFall, StepOutcome, StepSetPoints, StrideFall, StrideOutcome, StrideSetPoints, Walker,
    WalkerParams,
};
pub use switches::{PhaseSwitches, SwitchWindow};
