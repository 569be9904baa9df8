//! The steady-state optimum of docs/model.md §10: the set-points that
//! minimise the deterministic walker's steady-state cost `J_inf(p)` at
//! constant belt speeds, found with argmin's Nelder–Mead (derivative-free:
//! `J_inf` is a simulation, and falls make it discontinuous), and compared
//! with where a learning run at those speeds ends.

use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;

use crate::config::{Config, ConfigError};
use crate::job::Job;
use crate::model::steady::{Settling, SteadyGait, steady_gait};
use crate::model::{Belt, MidstanceState, Schedule, SetPoints, StrideFall, StrideSetPoints, TAU, Walker, WalkerParams};
use crate::protocol::ProtocolPhase;

/// Strides walked at fixed set-points along a ramp from tied belts (at the
/// mean speed) to the target speeds, before settling: an abrupt split from
/// standstill at tied set-points can fall.
const APPROACH_STRIDES: usize = 30;
/// Model time of that ramp.
const APPROACH_RAMP: f64 = 30.0;

/// Cost of set-points whose steady gait falls: far above any walking cost.
pub(crate) const FALL_COST: f64 = 1e3;

/// Initial simplex steps per parameter (odd theta_end, ydot, push-off; even
/// theta_end, ydot, push-off, y_nom, sumy_nom).
const SIMPLEX_STEPS: [f64; 8] = [0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.01, 0.05];

/// Weight of the pull towards the starting set-points. The set-points are
/// redundant through the feedback (shifting `theta_end_nom` and `ydot_nom`
/// together can leave the gait unchanged), so `J_inf` has nearly flat
/// directions along which the simplex would drift; this tiny penalty picks
/// the optimum nearest the start without moving the cost measurably.
pub(crate) const ANCHOR: f64 = 1e-6;

/// The Nelder–Mead stops when the sample sd of its simplex's costs falls
/// below this (the costs are about 1: close to the rounding of a settled gait).
const SPREAD: f64 = 1e-13;

/// The comparison learning run: the tied minute at the mean speed before
/// the constant speeds (s), the ramp between them (s), and the model time of
/// a stride the protocol's length is reckoned with (a generous upper bound,
/// so that the run has its strides before the protocol ends).
const LEARN_TIED: f64 = 60.0;
const LEARN_RAMP: f64 = 10.0;
const STRIDE_TIME_BOUND: f64 = 5.0 * TAU;

/// Nelder–Mead iterations of `gaitsweep optimum` unless `--max-iters` says
/// otherwise (and of the report's convergence table).
pub const DEFAULT_MAX_ITERS: u64 = 4000;

/// Most Nelder–Mead iterations (each settles a gait: ~0.2 ms).
pub const MAX_ITERS: u64 = 1_000_000;

/// Why no optimum was found; `Display` is what the user reads.
#[derive(Debug, thiserror::Error)]
pub enum OptimumError {
    #[error(
        "belt {belt} speed {speed}: belt speeds are negative numbers (the belt moves backwards) in [-1, 0), no faster \
         than sqrt(g L), the walking limit (docs/model.md §0)"
    )]
    BeltSpeed { belt: u8, speed: f64 },
    #[error("--learn-strides {0}: at most {max} (0: no learning run)", max = crate::protocol::MAX_STRIDES)]
    LearnStrides(usize),
    #[error("--max-iters {0}: must be at least 1 and at most {MAX_ITERS}")]
    MaxIters(u64),
    #[error("the starting set-points fall on the way to these speeds: {0}")]
    FallsOnApproach(StrideFall),
    #[error("the starting set-points fall at these speeds: {0}")]
    FallsAtStart(StrideFall),
    #[error("the optimum falls: {0}")]
    OptimumFalls(StrideFall),
    #[error("Nelder-Mead failed: {0}")]
    Solver(String),
    #[error("Nelder-Mead found no point")]
    NoPoint,
    #[error(transparent)]
    Config(#[from] ConfigError),
}

/// The problem: `J_inf` at fixed speeds, each evaluation settling from the
/// same state so that the cost is a deterministic function of `p`, pulled
/// towards `anchor` ([`ANCHOR`]); the optimum's (docs/model.md §10), and
/// with `held` the landscape's held points' (§10.1).
pub(crate) struct SteadyCost<'a> {
    pub params: &'a WalkerParams,
    pub speeds: [f64; 2],
    pub fast: Belt,
    pub from: MidstanceState,
    pub how: Settling,
    /// The set-points the search starts from (the pull's centre).
    pub anchor: SetPoints,
    pub held: Option<Held>,
}

/// A measure of the gait held near a target by a quadratic penalty: the
/// cost adds `penalty * (measure - target)^2`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Held {
    pub measure: fn(&SteadyGait) -> f64,
    pub target: f64,
    pub penalty: f64,
}

impl CostFunction for SteadyCost<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, p: &Self::Param) -> Result<f64, argmin::core::Error> {
        let p = SetPoints::from_fn(|k| p[k]);
        let anchor: f64 = p.iter().zip(self.anchor.iter()).map(|(a, b)| (a - b) * (a - b)).sum();
        Ok(match steady_gait(self.params, self.speeds, self.fast, &p, &self.from, 0.0, self.how) {
            Ok(g) if g.objective.is_finite() => {
                let held = self.held.map_or(g.objective, |h| {
                    let miss = (h.measure)(&g) - h.target;
                    g.objective + h.penalty * miss * miss
                });
                held + ANCHOR * anchor
            }
            _ => FALL_COST,
        })
    }
}

/// The optimum found.
#[derive(Debug, Clone, PartialEq)]
pub struct Optimum {
    pub p: SetPoints,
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
    start: &SetPoints,
    how: Settling,
    max_iters: u64,
) -> Result<Optimum, OptimumError> {
    // Approach the speeds gradually, then settle the starting gait once;
    // every evaluation starts from there.
    let approach = approach_state(params, speeds, start)?;
    let settled = steady_gait(params, speeds, fast, start, &approach, 0.0, how).map_err(OptimumError::FallsAtStart)?;
    let problem = SteadyCost { params, speeds, fast, from: settled.state, how, anchor: *start, held: None };
    let start_cost = settled.objective;
    let (best, iterations) = nelder_mead(problem, start, max_iters)?;
    let p = best;
    let gait = steady_gait(params, speeds, fast, &p, &settled.state, 0.0, how).map_err(OptimumError::OptimumFalls)?;
    Ok(Optimum { p, gait, start_cost, iterations })
}

/// argmin's Nelder–Mead on `problem` from `start` (initial steps
/// [`SIMPLEX_STEPS`], stopping at a cost spread of [`SPREAD`] or `max_iters`):
/// the best set-points and the iterations taken. Shared by the optimum and
/// the landscape's held points (docs/model.md §10, §10.1).
pub(crate) fn nelder_mead<P>(problem: P, start: &SetPoints, max_iters: u64) -> Result<(SetPoints, u64), OptimumError>
where
    P: CostFunction<Param = Vec<f64>, Output = f64>,
{
    let mut simplex = vec![start.to_vec()];
    for (k, step) in SIMPLEX_STEPS.iter().enumerate() {
        let mut v = start.to_vec();
        v[k] += step;
        simplex.push(v);
    }
    let solver = NelderMead::new(simplex).with_sd_tolerance(SPREAD).map_err(|e| OptimumError::Solver(e.to_string()))?;
    let res = Executor::new(problem, solver)
        .configure(|s| s.max_iters(max_iters))
        .run()
        .map_err(|e| OptimumError::Solver(e.to_string()))?;
    let state = res.state();
    let best = state.get_best_param().ok_or(OptimumError::NoPoint)?;
    Ok((SetPoints::from_fn(|k| best[k]), state.get_iter()))
}

/// The state after walking `p` from the initial state along a ramp from
/// tied belts at the mean speed to `speeds`.
pub fn approach_state(params: &WalkerParams, speeds: [f64; 2], p: &SetPoints) -> Result<MidstanceState, OptimumError> {
    check_speeds(speeds)?;
    let mean = 0.5 * (speeds[0] + speeds[1]);
    // The last segment is flat: outside the knots speeds extrapolate linearly (docs/model.md §1).
    let schedule = Schedule::new(
        vec![0.0, APPROACH_RAMP, 2.0 * APPROACH_RAMP],
        vec![mean, speeds[0], speeds[0]],
        vec![mean, speeds[1], speeds[1]],
    )
    .expect("increasing finite knots");
    let walker = Walker { schedule: &schedule, params };
    let sp = StrideSetPoints::from(p);
    let (mut s, mut t) = (MidstanceState::INITIAL, 0.0);
    for _ in 0..APPROACH_STRIDES {
        let out = walker.stride(&s, t, &sp, [0.0, 0.0]).map_err(OptimumError::FallsOnApproach)?;
        s = out.state();
        t = out.t_end();
    }
    Ok(s)
}

/// The faster belt (belt 1 when tied).
pub fn fast_belt(speeds: [f64; 2]) -> Belt {
    if speeds[1].abs() > speeds[0].abs() { Belt::Two } else { Belt::One }
}

/// Belt speeds are those a protocol may have: negative (the belts move
/// backwards), at most the walking limit in magnitude.
fn check_speeds(speeds: [f64; 2]) -> Result<(), OptimumError> {
    for (belt, speed) in [(1, speeds[0]), (2, speeds[1])] {
        if !crate::protocol::valid_belt_speed(speed) {
            return Err(OptimumError::BeltSpeed { belt, speed });
        }
    }
    Ok(())
}

/// A comparison: the start, where a learning run at the same speeds ended,
/// and the optimum, each as a steady gait with its set-points.
#[derive(Debug, Clone)]
pub struct Comparison {
    pub speeds: [f64; 2],
    pub start: (SetPoints, Option<SteadyGait>),
    pub optimum: Optimum,
    /// The learning run, when one was asked for.
    pub learned: Option<Learned>,
}

/// Where a learning run at constant speeds ended.
#[derive(Debug, Clone)]
pub struct Learned {
    pub strides: usize,
    pub seed: u64,
    pub fall: Option<crate::job::JobFall>,
    pub p: Option<SetPoints>,
    pub gait: Option<SteadyGait>,
}

/// What `gaitsweep optimum` computes.
#[derive(Debug, Clone, Copy)]
pub struct OptimumRequest {
    pub speeds: [f64; 2],
    /// Strides of the comparison learning run (0: none) and its seed.
    pub learn_strides: usize,
    pub seed: u64,
    pub max_iters: u64,
}

impl Default for OptimumRequest {
    /// `gaitsweep optimum`'s defaults: tied belts at the controller's
    /// nominal speed, a comparison learning run of 20,000 strides with seed
    /// 1, and at most 4000 iterations.
    fn default() -> Self {
        let v = crate::model::Controller::default().v_nominal;
        OptimumRequest { speeds: [v, v], learn_strides: 20_000, seed: 1, max_iters: DEFAULT_MAX_ITERS }
    }
}

/// The protocol of the comparison learning run: a minute tied at the mean
/// speed, then these speeds (10 s ramp) for the rest.
fn constant_speed_protocol(config: &mut Config, speeds: [f64; 2], fast: Belt, strides: usize) {
    let mean = 0.5 * (speeds[0] + speeds[1]);
    let long = strides as f64 * STRIDE_TIME_BOUND;
    let phase = |label: &str, duration: f64, belt1: f64, belt2: f64| ProtocolPhase {
        label: Some(label.into()),
        duration,
        belt1,
        belt2,
        ramp: None,
        exo: false,
        leg1_inertia: 1.0,
        leg2_inertia: 1.0,
    };
    let p = &mut config.protocol;
    p.knots = None;
    p.transition = LEARN_RAMP;
    p.phases = vec![phase("approach", LEARN_TIED, mean, mean), phase("constant", long, speeds[0], speeds[1])];
    p.strides = Some(strides);
    p.fast_belt = Some(if fast == Belt::Two { 2 } else { 1 });
    p.name = "constant".into();
}

/// The optimum at `req.speeds` for `config`'s walker, the start's steady
/// gait, and where a learning run at those speeds ends.
pub fn compare(config: &Config, req: &OptimumRequest) -> Result<Comparison, OptimumError> {
    check_speeds(req.speeds)?;
    if req.learn_strides > crate::protocol::MAX_STRIDES {
        return Err(OptimumError::LearnStrides(req.learn_strides));
    }
    if !(1..=MAX_ITERS).contains(&req.max_iters) {
        return Err(OptimumError::MaxIters(req.max_iters));
    }
    let speeds = req.speeds;
    let fast = fast_belt(speeds);
    let how = config.analysis.settling();
    let start = config.learner.initial_set_points;
    let params = config.walker_params();
    let opt = optimum(&params, speeds, fast, &start, how, req.max_iters)?;
    let steady = |p: &SetPoints| {
        let from = approach_state(&params, speeds, p).unwrap_or(MidstanceState::INITIAL);
        steady_gait(&params, speeds, fast, p, &from, 0.0, how).ok()
    };
    let learned = if req.learn_strides > 0 {
        let mut c = config.clone();
        constant_speed_protocol(&mut c, speeds, fast, req.learn_strides);
        let r = Job::new(c)?.run(req.seed, &mut []);
        let gait = r.final_p_good.as_ref().and_then(steady);
        Some(Learned { strides: r.strides_walked, seed: req.seed, fall: r.fall, p: r.final_p_good, gait })
    } else {
        None
    };
    Ok(Comparison { speeds, start: (start, steady(&start)), optimum: opt, learned })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::INITIAL_SET_POINTS;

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

    #[test]
    fn optimum_errors_say_what_is_wrong() {
        let req = OptimumRequest { speeds: [0.3, -0.35], learn_strides: 0, seed: 1, max_iters: 10 };
        let e = compare(&Config::default(), &req).unwrap_err();
        let why = "belt speeds are negative numbers (the belt moves backwards) in [-1, 0), no faster than sqrt(g L), \
                   the walking limit (docs/model.md §0)";
        assert_eq!(e.to_string(), format!("belt 1 speed 0.3: {why}"));
        let fast = OptimumRequest { speeds: [-0.35, -1.5], ..req };
        assert_eq!(compare(&Config::default(), &fast).unwrap_err().to_string(), format!("belt 2 speed -1.5: {why}"));
        let too_long = OptimumRequest { speeds: [-0.35, -0.35], learn_strides: 10_000_001, ..req };
        let e = compare(&Config::default(), &too_long).unwrap_err();
        assert_eq!(e.to_string(), "--learn-strides 10000001: at most 10000000 (0: no learning run)");
        let e = compare(&Config::default(), &OptimumRequest { max_iters: 0, ..too_long }).unwrap_err();
        assert_eq!(e.to_string(), "--learn-strides 10000001: at most 10000000 (0: no learning run)");
        let e = compare(&Config::default(), &OptimumRequest { learn_strides: 0, max_iters: 0, ..too_long });
        assert_eq!(e.unwrap_err().to_string(), "--max-iters 0: must be at least 1 and at most 1000000");
        let e = approach_state(&WalkerParams::default(), [-0.35, f64::NAN], &INITIAL_SET_POINTS).unwrap_err();
        assert_eq!(e.to_string(), format!("belt 2 speed NaN: {why}"));
        // A start that stops the pendulum on the way falls.
        let mut slow = INITIAL_SET_POINTS;
        slow[2] = -1.0;
        let e = approach_state(&WalkerParams::default(), [-0.35, -0.35], &slow).unwrap_err();
        assert!(e.to_string().starts_with("the starting set-points fall on the way to these speeds: "), "{e}");
    }
}
