//! The 95 % range of each fitted parameter: the profile of the objective.
//!
//! Why a profile and not a parametric bootstrap: a bootstrap refits the
//! model to every resampled data set (hundreds of fits of R replicates
//! each), a profile walks out from the optimum along one parameter
//! (re-optimizing the others at each step) until the objective has risen by
//! the threshold: tens of evaluations per side, and it follows curved and
//! one-sided valleys (a parameter the data bound only from one side shows
//! as a range reaching its bound, which is what a user must be told).
//!
//! The threshold is the likelihood-ratio one for a least-squares fit with
//! unknown variance: `SSE(θ) - SSE(θ̂) = χ²₁(0.95) · s²`, with `s² =
//! SSE(θ̂) / (n - k)` the residual variance (n values, k free parameters),
//! so that the range does not depend on whether the data's sds are in the
//! right units. It does not include the model's own Monte Carlo error (the
//! mean of R replicates under common random numbers); more replicates make
//! that smaller.

use rayon::prelude::*;
use statrs::distribution::{ChiSquared, ContinuousCDF};

use super::objective::Objective;
use super::search::{Found, UnitCost, nelder_mead};

/// First step out from the optimum, in unit coordinates; steps double.
const FIRST_STEP: f64 = 0.01;
/// Bisections of the step that crossed the threshold.
const BISECTIONS: usize = 4;
/// Nelder–Mead iterations re-optimizing the other parameters at each step.
const INNER_ITERATIONS: u64 = 15;

/// One side of a parameter's range, in unit coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Side {
    /// Where the profile crosses the threshold (or the bound).
    pub u: f64,
    /// The profile stays below the threshold up to the bound: the data do
    /// not bound the parameter on this side within the search range.
    pub at_bound: bool,
}

/// The threshold of the objective's rise: `χ²₁(0.95) · SSE / (n - k)`;
/// NaN if there are no more values than parameters.
pub fn threshold(sse: f64, n: usize, k: usize) -> f64 {
    if n <= k {
        return f64::NAN;
    }
    let chi2 = ChiSquared::new(1.0).expect("one degree of freedom").inverse_cdf(0.95);
    chi2 * sse / (n - k) as f64
}

/// The profile at `u` of parameter `j`: the objective minimised over the
/// other parameters from `others` (their unit values); the minimum and
/// where the others went.
fn profile(objective: &Objective, j: usize, u: f64, others: &[f64], tolerance: f64) -> (f64, Vec<f64>) {
    let cost = UnitCost { objective, fixed: Some((j, u)) };
    if others.is_empty() {
        return (cost.at(&[u]), Vec::new());
    }
    let Found { u: full, sse } = nelder_mead(cost, others, 0.05, INNER_ITERATIONS, tolerance);
    let mut rest = full;
    rest.remove(j);
    (sse, rest)
}

/// Walks parameter `j` from the optimum `best` in direction `dir` (±1)
/// until the profile rises above `best.sse + rise`: doubling steps, then
/// bisection of the last one, the crossing interpolated linearly.
pub fn side(objective: &Objective, best: &Found, j: usize, dir: f64, rise: f64) -> Side {
    let level = best.sse + rise;
    // The re-optimization stops once its simplex differs by a hundredth of the rise.
    let tolerance = 0.01 * rise;
    let u0 = best.u[j];
    let mut others: Vec<f64> = best.u.iter().enumerate().filter(|&(i, _)| i != j).map(|(_, &v)| v).collect();
    let (mut inside, mut inside_f) = (0.0, best.sse);
    let mut t = FIRST_STEP;
    let bound = if dir > 0.0 { 1.0 - u0 } else { u0 };
    if !rise.is_finite() || bound <= 0.0 {
        return Side { u: u0, at_bound: bound <= 0.0 };
    }
    let (mut outside, mut outside_f) = loop {
        let t_now = t.min(bound);
        let (f, rest) = profile(objective, j, u0 + dir * t_now, &others, tolerance);
        if f > level {
            break (t_now, f);
        }
        (inside, inside_f, others) = (t_now, f, rest);
        if t_now >= bound {
            return Side { u: u0 + dir * bound, at_bound: true };
        }
        t *= 2.0;
    };
    for _ in 0..BISECTIONS {
        let mid = 0.5 * (inside + outside);
        let (f, rest) = profile(objective, j, u0 + dir * mid, &others, tolerance);
        if f > level {
            (outside, outside_f) = (mid, f);
        } else {
            (inside, inside_f, others) = (mid, f, rest);
        }
    }
    let crossing = if outside_f.is_finite() && outside_f > inside_f {
        inside + (outside - inside) * (level - inside_f) / (outside_f - inside_f)
    } else {
        inside
    };
    Side { u: u0 + dir * crossing, at_bound: false }
}

/// Both sides of every parameter's range, the 2k walks in parallel.
pub fn ranges(objective: &Objective, best: &Found, rise: f64) -> Vec<(Side, Side)> {
    let k = best.u.len();
    let walks: Vec<(usize, f64)> = (0..k).flat_map(|j| [(j, -1.0), (j, 1.0)]).collect();
    let sides: Vec<Side> = walks.par_iter().map(|&(j, dir)| side(objective, best, j, dir, rise)).collect();
    sides.chunks(2).map(|s| (s[0], s[1])).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_threshold_is_chi_square_times_the_residual_variance() {
        assert!((threshold(10.0, 12, 2) - 3.841458820694124).abs() < 1e-9);
        assert!(threshold(1.0, 2, 2).is_nan());
    }
}
