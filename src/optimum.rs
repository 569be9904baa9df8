//! The steady-state optimum of MODEL.md §10: the set-points that minimise
//! the deterministic walker's steady-state cost `J_inf(p)` at constant belt
//! speeds, found with argmin's Nelder–Mead (derivative-free: `J_inf` is a
//! simulation, and falls make it discontinuous).

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;

use crate::model::steady::{Settling, SteadyGait, steady_gait};
use crate::model::{Belt, MidstanceState, Schedule, StrideSetPoints, Walker, WalkerParams};

/// Strides walked at fixed set-points along a ramp from tied belts (at the
/// mean speed) to the target speeds, before settling: an abrupt split from
/// standstill at tied set-points can fall.
const APPROACH_STRIDES: usize = 30;
/// Model time of that ramp.
const APPROACH_RAMP: f64 = 30.0;

/// Cost of set-points whose steady gait falls: far above any walking cost.
const FALL_COST: f64 = 1e3;

/// Initial simplex steps per parameter (odd theta_end, ydot, push-off; even
/// theta_end, ydot, push-off, y_nom, sumy_nom).
const SIMPLEX_STEPS: [f64; 8] = [0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.05];

/// Weight of the pull towards the starting set-points. The set-points are
/// redundant through the feedback (shifting `theta_end_nom` and `ydot_nom`
/// together can leave the gait unchanged), so `J_inf` has nearly flat
/// directions along which the simplex would drift; this tiny penalty picks
/// the optimum nearest the start without moving the cost measurably.
const ANCHOR: f64 = 1e-6;

/// The problem: `J_inf` at fixed speeds, each evaluation settling from the
/// same state so that the cost is a deterministic function of `p`.
struct SteadyCost<'a> {
    params: &'a WalkerParams,
    speeds: [f64; 2],
    fast: Belt,
    from: MidstanceState,
    how: Settling,
    start: [f64; 8],
}

impl CostFunction for SteadyCost<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, p: &Self::Param) -> Result<f64, argmin::core::Error> {
        let p: [f64; 8] = std::array::from_fn(|k| p[k]);
        let anchor: f64 = p.iter().zip(&self.start).map(|(a, b)| (a - b) * (a - b)).sum();
        Ok(match steady_gait(self.params, self.speeds, self.fast, &p, &self.from, 0.0, self.how) {
            Ok(g) if g.objective.is_finite() => g.objective + ANCHOR * anchor,
            _ => FALL_COST,
        })
    }
}

/// The optimum found.
#[derive(Debug, Clone, PartialEq)]
pub struct Optimum {
    pub p: [f64; 8],
    pub gait: SteadyGait,
    /// The cost at the starting set-points, for comparison.
    pub start_cost: f64,
    pub iterations: u64,
}

/// Minimises `J_inf` from `start` at constant `speeds`.
pub fn optimum(
    params: &WalkerParams,
    speeds: [f64; 2],
    fast: Belt,
    start: &[f64; 8],
    how: Settling,
    max_iters: u64,
) -> Result<Optimum, String> {
    // Approach the speeds gradually, then settle the starting gait once;
    // every evaluation starts from there.
    let approach = approach_state(params, speeds, start)?;
    let settled = steady_gait(params, speeds, fast, start, &approach, 0.0, how)
        .map_err(|f| format!("the starting set-points fall at these speeds: {f}"))?;
    let problem = SteadyCost { params, speeds, fast, from: settled.state, how, start: *start };
    let start_cost = settled.objective;
    let mut simplex = vec![start.to_vec()];
    for (k, step) in SIMPLEX_STEPS.iter().enumerate() {
        let mut v = start.to_vec();
        v[k] += step;
        simplex.push(v);
    }
    let solver = NelderMead::new(simplex).with_sd_tolerance(1e-13).map_err(|e| e.to_string())?;
    let res = Executor::new(problem, solver)
        .configure(|s| s.max_iters(max_iters))
        .run()
        .map_err(|e| format!("Nelder-Mead failed: {e}"))?;
    let state = res.state();
    let best = state.get_best_param().ok_or("Nelder-Mead found no point")?.clone();
    let iterations = state.get_iter();
    let p: [f64; 8] = std::array::from_fn(|k| best[k]);
    let gait = steady_gait(params, speeds, fast, &p, &settled.state, 0.0, how)
        .map_err(|f| format!("the optimum falls: {f}"))?;
    Ok(Optimum { p, gait, start_cost, iterations })
}

/// The state after walking `p` from the initial state along a ramp from
/// tied belts at the mean speed to `speeds`.
pub fn approach_state(params: &WalkerParams, speeds: [f64; 2], p: &[f64; 8]) -> Result<MidstanceState, String> {
    let mean = 0.5 * (speeds[0] + speeds[1]);
    // The last segment is flat: outside the knots speeds extrapolate linearly (MODEL.md §1).
    let schedule = Schedule::new(
        vec![0.0, APPROACH_RAMP, 2.0 * APPROACH_RAMP],
        vec![mean, speeds[0], speeds[0]],
        vec![mean, speeds[1], speeds[1]],
    )
    .map_err(|e| e.to_string())?;
    let walker = Walker { schedule: &schedule, params };
    let sp = StrideSetPoints::from_learned(p);
    let (mut s, mut t) = (MidstanceState::INITIAL, 0.0);
    for _ in 0..APPROACH_STRIDES {
        let out = walker
            .stride(&s, t, &sp, [0.0, 0.0])
            .map_err(|f| format!("the starting set-points fall on the way to these speeds: {f}"))?;
        s = out.state();
        t = out.t_end();
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learner::INITIAL_SET_POINTS;

    #[test]
    fn the_tied_optimum_is_symmetric_and_cheaper_than_the_start() {
        let params = WalkerParams::default();
        let o = optimum(&params, [-0.35, -0.35], Belt::One, &INITIAL_SET_POINTS, Settling::default(), 3000).unwrap();
        assert!(o.gait.objective < o.start_cost, "{} vs {}", o.gait.objective, o.start_cost);
        assert!(o.gait.step_length_asymmetry.abs() < 2e-3, "{:?}", o.gait);
        assert!(o.gait.step_time_asymmetry.abs() < 2e-3, "{:?}", o.gait);
        // The push-off angles reached are equal (the set-points themselves are redundant).
        assert!((o.gait.theta_end[0] - o.gait.theta_end[1]).abs() < 1e-3, "{:?}", o.gait);
    }

    #[test]
    fn the_split_optimum_costs_less_than_the_tied_set_points_there() {
        let params = WalkerParams::default();
        let o = optimum(&params, [-0.5, -0.25], Belt::One, &INITIAL_SET_POINTS, Settling::default(), 3000).unwrap();
        assert!(o.gait.objective < o.start_cost - 1e-3, "{} vs {}", o.gait.objective, o.start_cost);
        assert!(o.gait.spread < 1e-6, "{}", o.gait.spread);
    }
}
