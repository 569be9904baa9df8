//! gaitsweep: reproducible parameter sweeps of an exploration-based model of
//! human locomotor adaptation (see MODEL.md).

pub mod config;
pub mod job;
pub mod learner;
pub mod model;
pub mod noise;
pub mod numerics;
pub mod paths;
pub mod protocol;
pub mod reference;
