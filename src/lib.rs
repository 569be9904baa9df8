//! gaitsweep: reproducible parameter sweeps of an exploration-based model of
//! human locomotor adaptation (see docs/model.md).

// `!(x > 0.0)` is how this crate says "not positive, or NaN": deliberate.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cli;
pub mod config;
pub mod diagnostics;
pub mod export;
pub mod job;
pub mod learner;
pub mod metrics;
pub mod model;
pub mod noise;
pub mod numerics;
pub mod optimum;
pub mod paths;
pub mod protocol;
pub mod reference;
pub mod report;
pub mod summary;
pub mod sweep;
pub mod validate;
