//! The search of a fit, in the unit cube of the free parameters' search
//! scales (log for positive bounds, `Free::value`): a coarse start (a grid
//! for one parameter, a Latin hypercube for more), evaluated in one
//! parallel batch, then argmin's Nelder–Mead (derivative-free: the
//! objective is a simulation, and falls make it discontinuous) from the
//! best start points, those local searches in parallel.
//!
//! Bounds: the optimizer sees the objective at the point clamped into the
//! cube plus a penalty growing with the distance outside, so it never
//! leaves the bounds for good and every value it reports lies within them.

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::SeedableRng;
use rand_distr::{Distribution, StandardUniform};
use rayon::prelude::*;

use super::objective::Objective;

/// Weight of the penalty for leaving the unit cube, relative to the
/// objective there (a step of 0.1 outside costs 10 times the objective).
const OUTSIDE: f64 = 1e3;

/// A local search stops when the sample sd of its simplex's objectives is
/// below this fraction of the objective it started from (so the stop does
/// not depend on the data's units)...
pub const RELATIVE_TOLERANCE: f64 = 1e-6;
/// ...of at least this much (an objective of 0 still stops).
pub const TOLERANCE_FLOOR: f64 = 1e-12;

/// The sd at which a local search from an objective of `sse` stops.
pub fn stopping_tolerance(sse: f64) -> f64 {
    RELATIVE_TOLERANCE * sse.abs().max(TOLERANCE_FLOOR)
}

/// Initial simplex step of a local search from a start point: half the
/// start points' spacing along an axis (`0.5 / start_points`), at least this.
const MIN_START_STEP: f64 = 0.02;

/// How much searching a fit may do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Budget {
    /// Points of the coarse start.
    pub start_points: usize,
    /// Local searches, from that many of the best start points.
    pub local_searches: usize,
    /// Nelder–Mead iterations of each local search at most.
    pub iterations: u64,
}

impl Default for Budget {
    fn default() -> Self {
        Budget { start_points: 24, local_searches: 3, iterations: 60 }
    }
}

/// The objective in unit coordinates, optionally with coordinate `fixed.0`
/// held at `fixed.1` (the optimizer then moves the others: a profile).
pub struct UnitCost<'o, 'a> {
    pub objective: &'o Objective<'a>,
    pub fixed: Option<(usize, f64)>,
}

impl UnitCost<'_, '_> {
    /// The full unit point of the optimizer's point `v`.
    pub fn full(&self, v: &[f64]) -> Vec<f64> {
        match self.fixed {
            None => v.to_vec(),
            Some((k, u)) => {
                let mut out = v.to_vec();
                out.insert(k, u);
                out
            }
        }
    }

    /// The objective at unit point `u` clamped into the cube, plus the
    /// penalty for the distance outside.
    pub fn at(&self, u: &[f64]) -> f64 {
        let inside: Vec<f64> = u.iter().map(|v| v.clamp(0.0, 1.0)).collect();
        let x: Vec<f64> = self.objective.free.iter().zip(&inside).map(|(f, &v)| f.value(v)).collect();
        let f = self.objective.sse(&x);
        let out: f64 = u.iter().zip(&inside).map(|(a, b)| (a - b) * (a - b)).sum();
        if out > 0.0 { f + OUTSIDE * out * (1.0 + f.abs()) } else { f }
    }
}

impl CostFunction for UnitCost<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, v: &Self::Param) -> Result<f64, argmin::core::Error> {
        Ok(self.at(&self.full(v)))
    }
}

/// The coarse start: `n` points of the unit cube of dimension `k`. One
/// parameter: the grid of cell centres; more: a Latin hypercube (one
/// point in each of `n` slices of every axis, the slices paired at
/// random) drawn from `seed`.
pub fn start_points(k: usize, n: usize, seed: u64) -> Vec<Vec<f64>> {
    let n = n.max(1);
    let centre = |i: usize| (i as f64 + 0.5) / n as f64;
    if k == 1 {
        return (0..n).map(|i| vec![centre(i)]).collect();
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut axes = Vec::with_capacity(k);
    for _ in 0..k {
        // A random permutation of the slices: sort them by random keys.
        let mut keyed: Vec<(f64, usize)> = (0..n).map(|i| (StandardUniform.sample(&mut rng), i)).collect();
        keyed.sort_by(|a, b| a.0.total_cmp(&b.0));
        let jitter: Vec<f64> = (0..n).map(|_| StandardUniform.sample(&mut rng)).collect();
        axes.push(keyed.iter().zip(jitter).map(|(&(_, i), j)| (i as f64 + j) / n as f64).collect::<Vec<f64>>());
    }
    (0..n).map(|i| axes.iter().map(|a| a[i]).collect()).collect()
}

/// A local search's answer: the unit point and its objective.
#[derive(Debug, Clone, PartialEq)]
pub struct Found {
    pub u: Vec<f64>,
    pub sse: f64,
}

/// Nelder–Mead on `cost` from `start` with initial steps `step` (each
/// vertex moves one coordinate, inwards where outwards would leave the
/// cube), at most `iterations` iterations; stops when the simplex's costs
/// differ by less than `tolerance` (sample sd).
pub fn nelder_mead(cost: UnitCost, start: &[f64], step: f64, iterations: u64, tolerance: f64) -> Found {
    let (objective, fixed) = (cost.objective, cost.fixed);
    let mut simplex = vec![start.to_vec()];
    for k in 0..start.len() {
        let mut v = start.to_vec();
        v[k] += if v[k] + step <= 1.0 { step } else { -step };
        simplex.push(v);
    }
    let fallback = Found { u: cost.full(start), sse: cost.cost(&start.to_vec()).unwrap_or(f64::INFINITY) };
    let Ok(solver) = NelderMead::new(simplex).with_sd_tolerance(tolerance.max(0.0)) else {
        return fallback;
    };
    match Executor::new(cost, solver).configure(|s| s.max_iters(iterations)).run() {
        Ok(res) => {
            let state = res.state();
            match state.get_best_param() {
                Some(best) if state.get_best_cost() <= fallback.sse => {
                    let unit = UnitCost { objective, fixed };
                    let u: Vec<f64> = unit.full(best).iter().map(|v| v.clamp(0.0, 1.0)).collect();
                    Found { sse: state.get_best_cost(), u }
                }
                _ => fallback,
            }
        }
        Err(_) => fallback,
    }
}

/// What the search did: the best point, the start's points and values.
#[derive(Debug, Clone, PartialEq)]
pub struct Searched {
    pub best: Found,
    pub starts: Vec<Found>,
    pub locals: Vec<Found>,
}

/// The coarse start, then Nelder–Mead from its best points (in parallel);
/// the best point found. The tolerance is relative to the best start's
/// objective, so the stop does not depend on the data's units.
pub fn search(objective: &Objective, budget: &Budget, seed: u64) -> Searched {
    let k = objective.free.len();
    let points = start_points(k, budget.start_points, seed);
    let x_of = |u: &[f64]| -> Vec<f64> { objective.free.iter().zip(u).map(|(f, &v)| f.value(v)).collect() };
    let xs: Vec<Vec<f64>> = points.iter().map(|u| x_of(u)).collect();
    let values = objective.sse_many(&xs);
    let starts: Vec<Found> = points.into_iter().zip(values).map(|(u, sse)| Found { u, sse }).collect();
    let mut order: Vec<usize> = (0..starts.len()).collect();
    order.sort_by(|&a, &b| starts[a].sse.total_cmp(&starts[b].sse).then(a.cmp(&b)));
    let best_start = starts[order[0]].sse;
    let tolerance = if best_start.is_finite() { stopping_tolerance(best_start) } else { 0.0 };
    let step = (0.5 / budget.start_points.max(1) as f64).max(MIN_START_STEP);
    let chosen: Vec<&Found> = order.iter().take(budget.local_searches.max(1)).map(|&i| &starts[i]).collect();
    let locals: Vec<Found> = chosen
        .par_iter()
        .map(|s| nelder_mead(UnitCost { objective, fixed: None }, &s.u, step, budget.iterations, tolerance))
        .collect();
    let mut best = starts[order[0]].clone();
    for l in &locals {
        if l.sse < best.sse {
            best = l.clone();
        }
    }
    Searched { best, starts, locals }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn start_points_are_a_grid_for_one_parameter_and_a_latin_hypercube_for_more() {
        assert_eq!(start_points(1, 4, 1), vec![vec![0.125], vec![0.375], vec![0.625], vec![0.875]]);
        let p = start_points(3, 10, 7);
        assert_eq!(p, start_points(3, 10, 7));
        assert_ne!(p, start_points(3, 10, 8));
        for axis in 0..3 {
            let mut slices: Vec<usize> = p.iter().map(|u| (u[axis] * 10.0).floor() as usize).collect();
            slices.sort_unstable();
            assert_eq!(slices, (0..10).collect::<Vec<_>>());
        }
    }
}
