//! Searches on the sweep engine instead of dense grids: [`locate`] finds,
//! per cell, the level of one axis where a measure crosses a target
//! (docs/model.md §14), in rounds of probe jobs that are jobs of the sweep
//! (seeded, journaled, resumable).
//!
//! By concern: [`spec`] reads the `[locate]` table, [`probe`] decides a
//! cell's next probes from its results (with [`psi`], the posterior of its
//! crossing and the choice of probes), [`locate`] runs the rounds and
//! writes the tables, [`merge`] merges a search's folder as `gaitsweep
//! merge` does any, [`figure`] draws the boundary.

pub mod figure;
pub mod locate;
pub mod merge;
pub mod probe;
pub mod psi;
pub mod spec;

pub use locate::{LocateError, LocateOptions, LocateReport, Threshold, locate};
pub use spec::{LocateSpec, LocateSpecError};
