//! Global sensitivity indices from a design's outputs, by SALib 1.6's
//! estimators: Sobol' indices ([`SobolOutputs`], SALib's
//! `analyze.sobol.analyze`) and Morris screening ([`MorrisOutputs`],
//! SALib's `analyze.morris.analyze`).
//!
//! An analysis holds one `f64` per design row (and a bit saying it was
//! given): the caller feeds the rows' outputs in any order, by design row
//! ([`SobolOutputs::set`]), then asks for the table. A row whose output is
//! NaN or infinite, or that was never given, has no output: the sample
//! (Sobol': its whole block of `D + 2` or `2D + 2` rows) or trajectory
//! (Morris: its `D + 1` rows) it belongs to is left out, and the table says
//! how many were. The point estimates are then SALib's on the remaining
//! samples or trajectories, in SALib's arithmetic (see [`numpy`]); the
//! confidence half-widths are SALib's bootstrap, with the resamples drawn
//! from ChaCha20 ([`Bootstrap`]), not numpy's.

mod morris;
pub mod normal;
pub mod numpy;
mod sobol;

pub use morris::{MorrisOutputs, MorrisRow, MorrisTable, Trajectories};
pub use sobol::{FirstOrder, SecondOrder, SobolOutputs, SobolTable};

use crate::design::draw::{Stream, below, stream_rng};

/// What is wrong with the outputs given to an analysis, or its options.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    #[error("design row {row} is out of range: the design has {rows} rows (0 to {})", .rows.saturating_sub(1))]
    RowOutOfRange { row: usize, rows: usize },
    #[error("design row {row} is given twice: each row has one output (the mean of its replicates)")]
    RowGivenTwice { row: usize },
    #[error(
        "only {complete} of {total} {unit} have an output at every row: the indices need at least 2 ({unit} with \
         a row without output are left out)"
    )]
    TooFewComplete { complete: usize, total: usize, unit: &'static str },
    #[error("conf_level = {conf_level:?}: must be between 0 and 1, both excluded (0.95 for 95 % intervals)")]
    ConfLevel { conf_level: f64 },
    #[error("num_resamples = {num_resamples}: must be at least 2 (the half-width is a standard deviation of them)")]
    TooFewResamples { num_resamples: usize },
    #[error(
        "{values} values are not whole Morris trajectories of {} rows of {parameters} parameters",
        .parameters + 1
    )]
    NotTrajectories { values: usize, parameters: usize },
    #[error("trajectory {trajectory}, step {step}: {changed} parameters change; a Morris step changes exactly one")]
    NotAStep { trajectory: usize, step: usize, changed: usize },
    #[error("trajectory {trajectory}: parameter {parameter} moves more than once")]
    MovesTwice { trajectory: usize, parameter: usize },
}

/// The bootstrap of the confidence half-widths: SALib 1.6's defaults
/// (`num_resamples = 100`, `conf_level = 0.95`) and a seed.
///
/// A half-width is `z * s`, where `z` is the standard normal quantile
/// `Phi^-1(0.5 + conf_level / 2)` (1.96 for 0.95) and `s` the standard
/// deviation (`ddof = 1`) of the index over `num_resamples` resamples, each
/// of `N` samples (Sobol') or `r` trajectories (Morris) drawn with
/// replacement, as SALib computes it. SALib draws the resamples from
/// numpy's generator; here they come from the ChaCha20 stream
/// [`Stream::Bootstrap`] of `seed`, so the half-widths are a different
/// draw of the same bootstrap: not equal to SALib's, equal in distribution.
/// Every measure of one analysis seed gets the same resamples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bootstrap {
    pub num_resamples: usize,
    pub conf_level: f64,
    pub seed: u64,
}

impl Bootstrap {
    /// SALib's defaults with `seed`.
    pub fn new(seed: u64) -> Bootstrap {
        Bootstrap { num_resamples: 100, conf_level: 0.95, seed }
    }

    /// Checks the options and gives `z`.
    fn z(&self) -> Result<f64, AnalysisError> {
        if !(self.conf_level > 0.0 && self.conf_level < 1.0) {
            return Err(AnalysisError::ConfLevel { conf_level: self.conf_level });
        }
        if self.num_resamples < 2 {
            return Err(AnalysisError::TooFewResamples { num_resamples: self.num_resamples });
        }
        Ok(normal::quantile(0.5 + self.conf_level / 2.0))
    }

    /// The resamples: `num_resamples` lists of `n` indices in `0..n`, drawn
    /// resample after resample, to `each` in turn.
    fn resamples(&self, n: usize, mut each: impl FnMut(&[usize])) {
        let mut rng = stream_rng(self.seed, Stream::Bootstrap);
        let mut picks = vec![0usize; n];
        for _ in 0..self.num_resamples {
            for p in &mut picks {
                *p = below(&mut rng, n as u64) as usize;
            }
            each(&picks);
        }
    }
}

/// One `f64` per design row, and whether it was given.
#[derive(Debug, Clone, PartialEq)]
struct RowValues {
    values: Vec<f64>,
    given: Vec<u64>,
}

impl RowValues {
    fn new(rows: usize) -> RowValues {
        RowValues { values: vec![f64::NAN; rows], given: vec![0; rows.div_ceil(64)] }
    }

    fn rows(&self) -> usize {
        self.values.len()
    }

    fn set(&mut self, row: usize, value: f64) -> Result<(), AnalysisError> {
        if row >= self.values.len() {
            return Err(AnalysisError::RowOutOfRange { row, rows: self.values.len() });
        }
        let (word, bit) = (row / 64, 1u64 << (row % 64));
        if self.given[word] & bit != 0 {
            return Err(AnalysisError::RowGivenTwice { row });
        }
        self.given[word] |= bit;
        self.values[row] = value;
        Ok(())
    }

    /// The row's output: given, and finite.
    fn output(&self, row: usize) -> Option<f64> {
        Some(self.values[row]).filter(|v| v.is_finite() && self.given[row / 64] & (1 << (row % 64)) != 0)
    }

    /// The units (samples, trajectories) of `len` rows each whose rows all
    /// have an output.
    fn complete_units(&self, len: usize) -> Vec<usize> {
        (0..self.rows() / len).filter(|u| (u * len..(u + 1) * len).all(|r| self.output(r).is_some())).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_are_given_once_each_and_in_range() {
        let mut v = RowValues::new(130);
        v.set(129, 1.0).unwrap();
        v.set(0, f64::NAN).unwrap();
        assert_eq!(
            v.set(129, 2.0).unwrap_err().to_string(),
            "design row 129 is given twice: each row has one output (the mean of its replicates)"
        );
        assert_eq!(
            v.set(130, 2.0).unwrap_err().to_string(),
            "design row 130 is out of range: the design has 130 rows (0 to 129)"
        );
        assert_eq!((v.output(129), v.output(0), v.output(5)), (Some(1.0), None, None));
    }

    #[test]
    fn options_are_checked_and_z_is_the_normal_quantile() {
        assert!((Bootstrap::new(0).z().unwrap() - 1.959963984540054).abs() < 1e-14);
        let bad = Bootstrap { conf_level: 1.0, ..Bootstrap::new(0) };
        assert_eq!(
            bad.z().unwrap_err().to_string(),
            "conf_level = 1.0: must be between 0 and 1, both excluded (0.95 for 95 % intervals)"
        );
        let few = Bootstrap { num_resamples: 1, ..Bootstrap::new(0) };
        assert_eq!(
            few.z().unwrap_err().to_string(),
            "num_resamples = 1: must be at least 2 (the half-width is a standard deviation of them)"
        );
    }
}
