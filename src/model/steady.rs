//! The steady gait of the deterministic walker at fixed set-points and
//! constant belt speeds (docs/model.md §10): its cost `J_inf(p)`, and the
//! gradient of that cost by central differences. The learner estimates this
//! gradient from noisy strides; these give the true value to compare with.

use super::gait::StrideGait;
use super::params::WalkerParams;
use super::schedule::{Belt, Schedule};
use super::setpoints::{SetPoints, StrideSetPoints};
use super::step::{MidstanceState, StepOutcome, StrideFall, StrideOutcome, Walker};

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
    /// What the cost is made of, averaged like `objective`.
    pub components: CostComponents,
}

/// The parts of a stride's cost (docs/model.md §3.6, §4), as rates (energy
/// per unit time, the stride's energy divided by its duration): positive work
/// of each leg's push-off, negative work of both heel strikes, the swing
/// cost, and the symmetry term. `objective = energy_weight * (positive_fast
/// + positive_slow + negative + swing) + symmetry`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CostComponents {
    /// `|ΔE_push| / 0.25` of the leg on the fast belt (its stance ends in that push-off).
    pub positive_fast: f64,
    /// The same of the leg on the slow belt.
    pub positive_slow: f64,
    /// `|ΔE_heel| / 1.2` of both heel strikes.
    pub negative: f64,
    /// `C1 + C3` of both steps.
    pub swing: f64,
    /// `(1 - λ) 10 (θ_end,odd - θ_end,even)²`.
    pub symmetry: f64,
}

impl CostComponents {
    /// The components of one stride on belts whose fast one is `fast`.
    pub fn of(params: &WalkerParams, out: &StrideOutcome, fast: Belt) -> CostComponents {
        let o = &params.objective;
        let duration = out.odd.duration() + out.even.duration();
        let push = |s: &StepOutcome| s.de_push.abs() / o.positive_work_efficiency / duration;
        // The odd step stands on belt 1 (docs/model.md §4).
        let (fast_step, slow_step) = if fast == Belt::Two { (&out.even, &out.odd) } else { (&out.odd, &out.even) };
        CostComponents {
            positive_fast: push(fast_step),
            positive_slow: push(slow_step),
            negative: (out.odd.de_heel.abs() + out.even.de_heel.abs()) / o.negative_work_efficiency / duration,
            swing: (out.odd.swing_cost1 + out.odd.swing_cost3 + out.even.swing_cost1 + out.even.swing_cost3) / duration,
            symmetry: out.objective - o.energy_weight * out.energy_rate,
        }
    }

    fn add(&mut self, other: &CostComponents, scale: f64) {
        self.positive_fast += scale * other.positive_fast;
        self.positive_slow += scale * other.positive_slow;
        self.negative += scale * other.negative;
        self.swing += scale * other.swing;
        self.symmetry += scale * other.symmetry;
    }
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
    let mut components = CostComponents::default();
    let n = how.average.max(1) as f64;
    for i in 0..how.settle + how.average {
        let out = walker.stride(&s, time, &sp, [0.0, 0.0])?;
        if i >= how.settle {
            sum_j += out.objective;
            sum_e += out.energy_rate;
            lo = lo.min(out.objective);
            hi = hi.max(out.objective);
            components.add(&CostComponents::of(params, &out, fast), 1.0 / n);
            last = Some((out, StrideGait::of(&out, last_pushoff, fast)));
        }
        last_pushoff = out.even.t_pushoff;
        s = out.state();
        time = out.t_end();
    }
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
        components,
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
    fn the_cost_components_add_up_to_the_objective() {
        let params = WalkerParams::default();
        let how = Settling::default();
        let from = MidstanceState::INITIAL;
        for (speeds, fast) in [([-0.38, -0.32], Belt::One), ([-0.32, -0.38], Belt::Two)] {
            let g = steady_gait(&params, speeds, fast, &INITIAL_SET_POINTS, &from, 0.0, how).unwrap();
            let c = g.components;
            let energy = c.positive_fast + c.positive_slow + c.negative + c.swing;
            assert!((energy - g.energy_rate).abs() < 1e-12, "{c:?} vs {}", g.energy_rate);
            assert!((0.75 * energy + c.symmetry - g.objective).abs() < 1e-12, "{c:?} vs {}", g.objective);
            assert!(c.positive_fast > 0.0 && c.positive_slow > 0.0 && c.negative > 0.0 && c.symmetry >= 0.0);
        }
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
