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
//! right units.
//!
//! The profile holds the model's random numbers fixed (the mean of R
//! replicates under common random numbers), so it misses the fit's own
//! Monte Carlo error: with other seeds the optimum moves. That part is
//! measured, not assumed: the fit is repeated from its optimum under
//! `SEED_REFITS` other sets of R replicates (`Objective::reseeded`), the
//! spread of the S + 1 optima (sample sd, S degrees of freedom) times
//! Student's t(0.975, S) is that error's 95 % half-width, and each side of
//! the range is the profile's distance and that half-width added in
//! quadrature (two independent errors: the data's noise and the model's),
//! on the search scale (log for positive bounds). More replicates make the
//! Monte Carlo part smaller.

use rayon::prelude::*;
use statrs::distribution::{ChiSquared, ContinuousCDF, StudentsT};

use super::objective::Objective;
use super::search::{Found, UnitCost, nelder_mead, stopping_tolerance};

/// First step out from the optimum, in unit coordinates; steps double.
const FIRST_STEP: f64 = 0.01;
/// Bisections of the step that crossed the threshold.
const BISECTIONS: usize = 4;
/// Nelder–Mead iterations re-optimizing the other parameters at each step.
const INNER_ITERATIONS: u64 = 15;
/// Initial simplex step of that re-optimization, in unit coordinates.
const INNER_STEP: f64 = 0.05;
/// It stops once its simplex's objectives differ (sd) by this fraction of
/// the threshold's rise.
const INNER_TOLERANCE: f64 = 0.01;
/// The ranges' confidence level: the profile's threshold is the χ²₁
/// quantile at it, the Monte Carlo half-width Student's t at its two-sided
/// quantile [`TWO_SIDED`].
const LEVEL: f64 = 0.95;
/// `1 - (1 - LEVEL) / 2`.
const TWO_SIDED: f64 = 0.975;
/// Initial simplex step of a refit under other seeds, from the optimum.
const REFIT_STEP: f64 = 0.02;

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
    let chi2 = ChiSquared::new(1.0).expect("one degree of freedom").inverse_cdf(LEVEL);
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
    let Found { u: full, sse } = nelder_mead(cost, others, INNER_STEP, INNER_ITERATIONS, tolerance);
    let mut rest = full;
    rest.remove(j);
    (sse, rest)
}

/// Walks parameter `j` from the optimum `best` in direction `dir` (±1)
/// until the profile rises above `best.sse + rise`: doubling steps, then
/// bisection of the last one, the crossing interpolated linearly.
pub fn side(objective: &Objective, best: &Found, j: usize, dir: f64, rise: f64) -> Side {
    let level = best.sse + rise;
    let tolerance = INNER_TOLERANCE * rise;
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

/// Sets of other seeds the fit is repeated under (docs/model.md §6: every
/// noise source draws from the replicate's seed).
pub const SEED_REFITS: u32 = 4;

/// The fit repeated from `best` under each of the sets 1 to `SEED_REFITS`
/// of other common random numbers, in parallel; each with the evaluations
/// it took.
pub fn refits(objective: &Objective, best: &Found, iterations: u64) -> Vec<(Found, usize)> {
    let tolerance = stopping_tolerance(best.sse);
    (1..=SEED_REFITS)
        .into_par_iter()
        .map(|set| {
            let other = objective.reseeded(set);
            let found =
                nelder_mead(UnitCost { objective: &other, fixed: None }, &best.u, REFIT_STEP, iterations, tolerance);
            (found, other.evaluations())
        })
        .collect()
}

/// The 95 % half-width of the Monte Carlo error of each unit coordinate:
/// t(0.975, S) times the sample sd of the fit's optimum `best` and the S
/// refits' (refits whose objective is not finite are left out; NaN if
/// fewer than two optima remain).
pub fn monte_carlo(best: &Found, refits: &[Found]) -> Vec<f64> {
    let optima: Vec<&Found> = std::iter::once(best).chain(refits.iter().filter(|f| f.sse.is_finite())).collect();
    let n = optima.len();
    if n < 2 {
        return vec![f64::NAN; best.u.len()];
    }
    let t = StudentsT::new(0.0, 1.0, (n - 1) as f64).expect("positive degrees of freedom").inverse_cdf(TWO_SIDED);
    (0..best.u.len())
        .map(|j| {
            let mean = optima.iter().map(|f| f.u[j]).sum::<f64>() / n as f64;
            let var = optima.iter().map(|f| (f.u[j] - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            t * var.sqrt()
        })
        .collect()
}

/// A side of the range widened by the Monte Carlo half-width `mc`: the
/// distance from the optimum `u0` and `mc` added in quadrature, within
/// the cube (reaching its edge counts as reaching the bound). A NaN `mc`
/// leaves the side as the profile found it.
pub fn widened(u0: f64, side: Side, mc: f64) -> Side {
    if !mc.is_finite() {
        return side;
    }
    let d = (side.u - u0).abs().hypot(mc);
    if side.u >= u0 {
        Side { u: (u0 + d).min(1.0), at_bound: side.at_bound || u0 + d >= 1.0 }
    } else {
        Side { u: (u0 - d).max(0.0), at_bound: side.at_bound || u0 - d <= 0.0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_threshold_is_chi_square_times_the_residual_variance() {
        assert!((threshold(10.0, 12, 2) - 3.841458820694124).abs() < 1e-9);
        assert!(threshold(1.0, 2, 2).is_nan());
    }

    #[test]
    fn the_monte_carlo_part_is_t_times_the_optima_sd_added_in_quadrature() {
        let at = |u: f64| Found { u: vec![u, 0.5], sse: 1.0 };
        let best = at(0.4);
        let refits = [at(0.5), at(0.3), at(0.4), Found { u: vec![0.9, 0.9], sse: f64::INFINITY }];
        let mc = monte_carlo(&best, &refits);
        // Optima 0.4, 0.5, 0.3, 0.4: sd sqrt(0.02 / 3), t(0.975, 3) = 3.182446.
        assert!((mc[0] - 3.182446305284263 * (0.02f64 / 3.0).sqrt()).abs() < 1e-12, "{mc:?}");
        assert_eq!(mc[1], 0.0);
        assert!(monte_carlo(&best, &[]).iter().all(|v| v.is_nan()));
        let low = widened(0.4, Side { u: 0.37, at_bound: false }, 0.04);
        assert!((low.u - 0.35).abs() < 1e-12 && !low.at_bound, "{low:?}");
        let high = widened(0.4, Side { u: 0.97, at_bound: false }, 0.5);
        assert_eq!(high, Side { u: 1.0, at_bound: true });
        assert_eq!(widened(0.4, Side { u: 0.3, at_bound: false }, f64::NAN), Side { u: 0.3, at_bound: false });
    }
}
