//! Morris screening from the outputs of Morris trajectories: SALib 1.6's
//! `SALib.analyze.morris.analyze(problem, X, Y, num_levels)` (without
//! groups, `scaled=False`).
//!
//! The elementary effect of the parameter that moves at a step is
//! `(y_up - y_down) / delta`, with `y_up` the output at the step's end
//! where the parameter is the higher and `delta = p / (2 (p - 1))` the jump
//! in the unit cube (SALib divides by it, not by the step in the
//! parameter's own units, and does not normalise the outputs). Over the `r`
//! trajectories (M. D. Morris 1991; F. Campolongo, J. Cariboni and A.
//! Saltelli, "An effective screening design for sensitivity analysis of
//! large models", Environ. Model. Softw. 22, 1509-1518, 2007):
//! `mu = mean(EE)`, `mu_star = mean(|EE|)`, `sigma = std(EE, ddof=1)`, in
//! numpy's arithmetic (SALib's effects are a transposed array, so numpy adds
//! them in order; with one parameter, pairwise). `mu_star_conf` is `z *
//! std(ddof=1)` of `mu_star` over bootstrap resamples of the `r` effects,
//! one set of resamples per parameter in turn, as SALib draws them.

use std::sync::Arc;

use super::numpy::Order;
use super::{AnalysisError, Bootstrap, RowValues};
use crate::design::{Design, Morris, Move, grid_jump};

/// What the analysis needs of a Morris design, shared by the outputs of
/// every measure: which parameter moves at each step, and whether up.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectories {
    parameters: usize,
    delta: f64,
    /// Trajectory after trajectory, its `D` steps in order.
    moves: Vec<Move>,
}

/// The outputs of one measure at the rows of a Morris design.
#[derive(Debug, Clone, PartialEq)]
pub struct MorrisOutputs {
    trajectories: Arc<Trajectories>,
    values: RowValues,
}

/// One parameter's Morris measures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MorrisRow {
    /// The parameter's column in the design.
    pub parameter: usize,
    pub mu: f64,
    pub mu_star: f64,
    pub sigma: f64,
    pub mu_star_conf: f64,
}

/// The measures of one output: a row per parameter, and how many
/// trajectories were used and left out.
#[derive(Debug, Clone, PartialEq)]
pub struct MorrisTable {
    pub rows: Vec<MorrisRow>,
    /// Trajectories with an output at each of their rows.
    pub trajectories: usize,
    /// Trajectories left out: some row without output.
    pub dropped: usize,
}

impl Trajectories {
    /// The steps of `design`'s trajectories.
    pub fn of(design: &Morris) -> Trajectories {
        let moves = (0..design.trajectories()).flat_map(|t| design.moves(t)).collect();
        Trajectories { parameters: design.parameters(), delta: design.delta(), moves }
    }

    /// The steps of trajectories given as their points (`values`: rows of
    /// `parameters` coordinates, trajectory after trajectory, as SALib's
    /// `X`) on a grid of `levels` levels: each step must change exactly one
    /// parameter, and each parameter move once a trajectory.
    pub fn from_points(parameters: usize, levels: u64, values: &[f64]) -> Result<Trajectories, AnalysisError> {
        let (d, len) = (parameters, parameters + 1);
        if d == 0 || values.is_empty() || !values.len().is_multiple_of(len * d) {
            return Err(AnalysisError::NotTrajectories { values: values.len(), parameters });
        }
        let trajectories = values.len() / (len * d);
        let mut moves = Vec::with_capacity(trajectories * d);
        for t in 0..trajectories {
            let mut moved = vec![false; d];
            for step in 0..d {
                let row = |k: usize| &values[(t * len + k) * d..(t * len + k + 1) * d];
                let (a, b) = (row(step), row(step + 1));
                let changed: Vec<usize> = (0..d).filter(|&j| a[j] != b[j]).collect();
                let &[parameter] = changed.as_slice() else {
                    return Err(AnalysisError::NotAStep { trajectory: t, step, changed: changed.len() });
                };
                if std::mem::replace(&mut moved[parameter], true) {
                    return Err(AnalysisError::MovesTwice { trajectory: t, parameter });
                }
                moves.push(Move { parameter, up: b[parameter] > a[parameter] });
            }
        }
        Ok(Trajectories { parameters, delta: grid_jump(levels), moves })
    }

    /// How many rows: `r (D + 1)`.
    pub fn rows(&self) -> usize {
        self.moves.len() / self.parameters * (self.parameters + 1)
    }
}

impl MorrisOutputs {
    /// No outputs yet, for the rows of `trajectories` (shared by every
    /// measure's outputs).
    pub fn new(trajectories: Arc<Trajectories>) -> MorrisOutputs {
        let values = RowValues::new(trajectories.rows());
        MorrisOutputs { trajectories, values }
    }

    /// The output at design row `row` (NaN: none).
    pub fn set(&mut self, row: usize, value: f64) -> Result<(), AnalysisError> {
        self.values.set(row, value)
    }

    /// The elementary effects of the complete trajectories, by parameter.
    fn effects(&self, kept: &[usize]) -> Vec<Vec<f64>> {
        let tr = &self.trajectories;
        let (d, len) = (tr.parameters, tr.parameters + 1);
        let y = &self.values.values;
        let mut ee = vec![Vec::with_capacity(kept.len()); d];
        for &t in kept {
            for (k, mv) in tr.moves[t * d..(t + 1) * d].iter().enumerate() {
                let (before, after) = (y[t * len + k], y[t * len + k + 1]);
                let (up, down) = if mv.up { (after, before) } else { (before, after) };
                ee[mv.parameter].push((up - down) / tr.delta);
            }
        }
        ee
    }

    /// `mu`, `mu_star`, `sigma` and `mu_star_conf` of each parameter.
    pub fn analyze(&self, bootstrap: &Bootstrap) -> Result<MorrisTable, AnalysisError> {
        let z = bootstrap.z()?;
        let d = self.trajectories.parameters;
        let len = d + 1;
        let total = self.values.rows() / len;
        let kept = self.values.complete_units(len);
        let r = kept.len();
        if r < 2 {
            return Err(AnalysisError::TooFewComplete { complete: r, total, unit: "trajectories" });
        }
        let ee = self.effects(&kept);
        let order = if d == 1 { Order::Pairwise } else { Order::Sequential };
        let mut rows: Vec<MorrisRow> = ee
            .iter()
            .enumerate()
            .map(|(parameter, e)| MorrisRow {
                parameter,
                mu: order.mean(r, &|i| e[i]),
                mu_star: order.mean(r, &|i| e[i].abs()),
                sigma: order.std(r, 1, &|i| e[i]),
                mu_star_conf: 0.0,
            })
            .collect();
        // One stream for all parameters, resamples of parameter 0 first.
        let mut resampled = vec![Vec::with_capacity(bootstrap.num_resamples); d];
        let pw = Order::Pairwise;
        let per_parameter = Bootstrap { num_resamples: bootstrap.num_resamples * d, ..*bootstrap };
        let mut count = 0;
        per_parameter.resamples(r, |picks| {
            let j = count / bootstrap.num_resamples;
            resampled[j].push(pw.mean(r, &|i| ee[j][picks[i]].abs()));
            count += 1;
        });
        for (row, m) in rows.iter_mut().zip(&resampled) {
            row.mu_star_conf = z * pw.std(m.len(), 1, &|b| m[b]);
        }
        Ok(MorrisTable { rows, trajectories: r, dropped: total - r })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_that_are_not_trajectories_are_refused() {
        // Two parameters: rows (0,0) -> (1,0) -> (1,1) is a trajectory.
        let good = [0.0, 0.0, 1.0, 0.0, 1.0, 1.0];
        let t = Trajectories::from_points(2, 2, &good).unwrap();
        assert_eq!(t.moves, [Move { parameter: 0, up: true }, Move { parameter: 1, up: true }]);
        assert_eq!((t.rows(), t.delta), (3, 1.0));
        let e = |v: &[f64]| Trajectories::from_points(2, 2, v).unwrap_err().to_string();
        assert_eq!(e(&good[..5]), "5 values are not whole Morris trajectories of 3 rows of 2 parameters");
        assert_eq!(
            e(&[0.0, 0.0, 1.0, 1.0, 1.0, 0.0]),
            "trajectory 0, step 0: 2 parameters change; a Morris step changes exactly one"
        );
        assert_eq!(e(&[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]), "trajectory 0: parameter 0 moves more than once");
    }
}
