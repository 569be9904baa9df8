//! gaitsweep: reproducible parameter sweeps of an exploration-based model of
//! human locomotor adaptation (see docs/model.md).

pub mod biped;
pub mod cli;
pub mod config;
pub mod design;
pub mod diagnostics;
pub mod export;
pub mod fit;
pub mod job;
pub mod landscape;
pub mod learner;
pub mod math;
pub mod metrics;
pub mod model;
pub mod noise;
pub mod numerics;
pub mod optimum;
pub mod paths;
pub mod platform;
pub mod protocol;
pub mod reference;
pub mod report;
pub mod search;
pub mod sensitivity;
pub mod sweep;
pub mod validate;
