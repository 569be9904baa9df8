//! The steady gait of the deterministic walker at fixed set-points and
//! constant belt speeds (docs/model.md §10): its cost `J_inf(p)`, and the
//! gradient of that cost by central differences. The learner estimates this
//! gradient from noisy strides; these give the true value to compare with.

use super::gait::StrideGait;
use super::params::WalkerParams;
use super::schedule::{Belt, Schedule};
use super::setpoints::{SetPoints, StrideSetPoints};
use super::step::{MidstanceState, StrideFall, Walker};

/// How a steady gait is reached: strides to settle, then strides averaged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settling {
    pub settle: usize,
    pub average: usize,
}

impl Default for Settling {
    fn default() -> Self {
        Settling { settle: 200, average: 10 }
    }
}

/// A settled two-step gait.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteadyGait {
    /// `J` and energy rate, averaged over the last strides.
    pub objective: f64,
    pub energy_rate: f64,
    /// Step length and step time asymmetry of the last stride (docs/model.md §8).
    pub step_length_asymmetry: f64,
    pub step_time_asymmetry: f64,
    /// Push-off angles of the last stride, odd and even step.
    pub theta_end: [f64; 2],
    /// Largest change of `J` between averaged strides: how settled it is.
    pub spread: f64,
    /// The state after the last stride, and its time.
    pub state: MidstanceState,
    pub t: f64,
}

/// Walks `p` from `state` at time `t` with the belts held at `speeds`,
/// noise-free and without learning, and returns the settled gait.
pub fn steady_gait(
    params: &WalkerParams,
    speeds: [f64; 2],
    fast: Belt,
    p: &SetPoints,
    state: &MidstanceState,
    t: f64,
    how: Settling,
) -> Result<SteadyGait, StrideFall> {
    let schedule = Schedule::constant(speeds[0], speeds[1]);
    let walker = Walker { schedule: &schedule, params };
    let sp = StrideSetPoints::from(p);
    let (mut s, mut time) = (*state, t);
    let (mut sum_j, mut sum_e) = (0.0, 0.0);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut last = None;
    let mut last_pushoff = f64::NAN;
    for i in 0..how.settle + how.average {
        let out = walker.stride(&s, time, &sp, [0.0, 0.0])?;
        if i >= how.settle {
            sum_j += out.objective;
            sum_e += out.energy_rate;
            lo = lo.min(out.objective);
            hi = hi.max(out.objective);
            last = Some((out, StrideGait::of(&out, last_pushoff, fast)));
        }
        last_pushoff = out.even.t_pushoff;
        s = out.state();
        time = out.t_end();
    }
    let n = how.average.max(1) as f64;
    let (out, gait) = last.expect("average >= 1 stride");
    Ok(SteadyGait {
        objective: sum_j / n,
        energy_rate: sum_e / n,
        step_length_asymmetry: gait.step_length_asymmetry,
        step_time_asymmetry: gait.step_time_asymmetry,
        theta_end: [out.odd.theta_end, out.even.theta_end],
        spread: hi - lo,
        state: s,
        t: time,
    })
}

/// The gradient of `J_inf` at `p` by central differences of step `h`
/// (each evaluation settles from the same `state`).
pub fn steady_gradient(
    params: &WalkerParams,
    speeds: [f64; 2],
    p: &SetPoints,
    state: &MidstanceState,
    t: f64,
    h: f64,
    how: Settling,
) -> Result<[f64; 8], StrideFall> {
    let mut g = [0.0; 8];
    for k in 0..8 {
        let (mut plus, mut minus) = (*p, *p);
        plus[k] += h;
        minus[k] -= h;
        let jp = steady_gait(params, speeds, Belt::One, &plus, state, t, how)?.objective;
        let jm = steady_gait(params, speeds, Belt::One, &minus, state, t, how)?.objective;
        g[k] = (jp - jm) / (2.0 * h);
    }
    Ok(g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::setpoints::INITIAL_SET_POINTS;

    #[test]
    fn the_initial_set_points_walk_a_settled_symmetric_gait_on_tied_belts() {
        let params = WalkerParams::default();
        let g = steady_gait(
            &params,
            [-0.35, -0.35],
            Belt::One,
            &INITIAL_SET_POINTS,
            &MidstanceState::INITIAL,
            0.0,
            Settling::default(),
        )
        .unwrap();
        assert!(g.spread < 1e-9, "{}", g.spread);
        assert!(g.step_length_asymmetry.abs() < 1e-5 && g.step_time_asymmetry.abs() < 1e-5, "{g:?}");
        // At lambda = 0.75 and no asymmetry, J = 0.75 E_rate.
        assert!((g.objective - 0.75 * g.energy_rate).abs() < 1e-12);
    }

    #[test]
    fn central_differences_agree_with_a_directional_derivative() {
        let params = WalkerParams::default();
        let (v, s) = ([-0.35, -0.35], MidstanceState::INITIAL);
        let how = Settling::default();
        let g = steady_gradient(&params, v, &INITIAL_SET_POINTS, &s, 0.0, 1e-5, how).unwrap();
        // Along a direction d: (J(p + e d) - J(p - e d)) / 2e = g . d.
        let d = [0.3, -0.2, 0.5, 0.1, -0.4, 0.2, 0.6, -0.1];
        let e = 2e-5;
        let at = |sign: f64| {
            let q = SetPoints::from_fn(|k| INITIAL_SET_POINTS[k] + sign * e * d[k]);
            steady_gait(&params, v, Belt::One, &q, &s, 0.0, how).unwrap().objective
        };
        let numeric = (at(1.0) - at(-1.0)) / (2.0 * e);
        let predicted: f64 = g.iter().zip(d).map(|(a, b)| a * b).sum();
        assert!((numeric - predicted).abs() < 1e-4 * (1.0 + predicted.abs()), "{numeric} vs {predicted}");
    }
}
