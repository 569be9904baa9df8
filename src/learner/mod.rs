//! The exploration-based learner of MODEL.md §5: each stride it explores
//! around the set-points it considers good, fits a linear model of the
//! stride-to-stride dynamics and cost over the last `N` strides, and steps
//! down the steady-state gradient of that model; a context memory pulls it
//! towards what was good before at the same belt speeds.
//!
//! The learner is a solver over the walker "problem": it proposes set-points
//! and learns from what the body reports, and knows nothing of physics,
//! files or sweeps.

pub mod lsq;
pub mod memory;
pub mod updating;

use serde::{Deserialize, Serialize};

pub use lsq::{FitFailure, LeastSquares, LinearModel, Window};
pub use memory::{Memory, cosine_to_descent, memory_weight};

/// The learner's settings (MODEL.md §5), defaults the reference's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearnerParams {
    /// Off: the set-points stay at their initial values, no exploration.
    pub enabled: bool,
    /// `alpha`.
    pub learning_rate: f64,
    /// `sigma`: exploration per parameter.
    pub exploration_std: f64,
    /// `N`: strides in the regression window (>= 13).
    pub memory_length: usize,
    /// Use the fitted dynamics in the gradient (`F (I - A)^-1 B`).
    pub internal_model: bool,
    /// `kappa`: rate of the pull towards memory.
    pub toward_memory_rate: f64,
    /// `mu`: rate of memory formation.
    pub memory_formation_rate: f64,
    /// Power of `(1 + c) / 2` in the memory weight.
    pub cosine_power: f64,
    /// Trust-region radius as a multiple of `sigma`; 0 turns it off.
    pub trust_region: f64,
    /// Seed variant: momentum `beta` on the gradient (0 = none).
    pub momentum: f64,
    /// Forward-difference step of memory formation (item 11).
    pub memory_step: f64,
    /// `E0`: initial energy memory.
    pub memory_energy: f64,
    /// `ctx0`: the context the memory is centred on.
    pub memory_context: [f64; 2],
    /// Initial `p` (and memory `c0`): tied walking at speed 0.35 (MODEL.md §2).
    pub initial_set_points: [f64; 8],
    /// The internal model also takes the time-periodic exoskeleton's pulse
    /// phase at the stride's first midstance as an input (its cosine and
    /// sine, two more regression columns; MODEL.md §7).
    pub phase_input: bool,
    /// Solve the least squares of item 9 by a QR of the whole window every
    /// stride (the reference path) instead of updating a factor as the
    /// window slides (the default, several times faster; the two agree to
    /// about 1e-10 per fit, see `learner::updating`).
    pub direct_least_squares: bool,
}

/// Initial `p` of MODEL.md §2.
pub const INITIAL_SET_POINTS: [f64; 8] = [
    0.328_221_262_798_818,
    0.310_751_796_902_254,
    0.153_556_843_539_029,
    0.328_221_491_356_562,
    0.310_751_694_570_805,
    0.153_557_221_281_688,
    -0.000_000_038_953_735,
    -0.000_000_038_953_735,
];

impl Default for LearnerParams {
    fn default() -> Self {
        LearnerParams {
            enabled: true,
            learning_rate: 0.00012,
            exploration_std: 0.0002,
            memory_length: 30,
            internal_model: true,
            toward_memory_rate: 0.01,
            memory_formation_rate: 0.03,
            cosine_power: 10.0,
            trust_region: 0.25,
            momentum: 0.0,
            memory_step: 1e-4,
            memory_energy: 0.051,
            memory_context: [-0.35, -0.35],
            initial_set_points: INITIAL_SET_POINTS,
            phase_input: false,
            direct_least_squares: false,
        }
    }
}

/// What the learner decided at the start of a stride (items 1–5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proposal {
    /// `p = p_bar + xi`: the set-points to try.
    pub p: [f64; 8],
    /// `p_bar` after its update.
    pub p_bar: [f64; 8],
    /// Memory prediction `p_mem` and `E_mem` for the current context.
    pub p_mem: [f64; 8],
    pub e_mem: f64,
    /// `c` of item 4 (None where undefined).
    pub cosine: Option<f64>,
    /// Weight of the pull towards memory.
    pub memory_weight: f64,
    /// Length of the gradient step, after the trust region.
    pub step_norm: f64,
    /// Whether the trust region cut the step.
    pub clipped: bool,
}

/// What the learner concluded at the end of a stride (items 8–11).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Learned {
    /// `g` after this stride's model update.
    pub gradient: [f64; 8],
    /// Residuals of the fit, when one was made.
    pub cost_residual: Option<f64>,
    pub dynamics_residual: Option<f64>,
    /// Why the fit failed, when it did (the gradient is then 0).
    pub failure: Option<FitFailure>,
    /// Whether memory formation ran.
    pub memory_formed: bool,
}

/// The learner's state between strides.
#[derive(Debug, Clone)]
pub struct Learner {
    params: LearnerParams,
    p_bar: [f64; 8],
    g: [f64; 8],
    q: [f64; 8],
    memory: Memory,
    window: Window,
    ctx: [f64; 2],
    stride: usize,
    last: Option<Proposal>,
}

impl Learner {
    /// A learner at its initial state; `ctx` is the initial context
    /// `(v_1(0), v_2(0))`.
    pub fn new(params: LearnerParams, ctx: [f64; 2]) -> Self {
        let p0 = params.initial_set_points;
        Learner {
            memory: Memory::new(p0, params.memory_context, params.memory_energy),
            window: Window::with_solver(
                params.memory_length,
                if params.phase_input { lsq::MAX_EXTRA } else { 0 },
                if params.direct_least_squares { LeastSquares::Direct } else { LeastSquares::Updating },
            ),
            p_bar: p0,
            g: [0.0; 8],
            q: [0.0; 8],
            ctx,
            stride: 0,
            last: None,
            params,
        }
    }

    pub fn params(&self) -> &LearnerParams {
        &self.params
    }

    /// The context used in the coming stride.
    pub fn context(&self) -> [f64; 2] {
        self.ctx
    }

    /// Items 1–5: the set-points to try this stride. `z` are the 8
    /// standard-normal exploration draws.
    pub fn propose(&mut self, z: &[f64; 8]) -> Proposal {
        self.stride += 1;
        let lp = &self.params;
        let p_mem = self.memory.control(&self.ctx);
        let e_mem = self.memory.energy(&self.ctx);
        if !lp.enabled {
            let prop = Proposal {
                p: self.p_bar,
                p_bar: self.p_bar,
                p_mem,
                e_mem,
                cosine: None,
                memory_weight: 0.0,
                step_norm: 0.0,
                clipped: false,
            };
            self.last = Some(prop);
            return prop;
        }
        // 1. Exploration.
        let xi: [f64; 8] = std::array::from_fn(|k| lp.exploration_std * z[k]);
        // 2. Gradient step, with momentum (seed variant) and trust region.
        for k in 0..8 {
            self.q[k] = lp.momentum * self.q[k] + (1.0 - lp.momentum) * self.g[k];
        }
        let mut step: [f64; 8] = std::array::from_fn(|k| -lp.learning_rate * self.q[k]);
        let mut step_norm = norm(&step);
        let mut clipped = false;
        if lp.trust_region > 0.0 {
            let max = lp.trust_region * lp.exploration_std * 8f64.sqrt();
            if step_norm > max {
                let f = max / step_norm;
                step.iter_mut().for_each(|s| *s *= f);
                step_norm = max;
                clipped = true;
            }
        }
        // 3–4. Memory prediction and the weight of the pull towards it.
        let d: [f64; 8] = std::array::from_fn(|k| p_mem[k] - self.p_bar[k]);
        let cosine = cosine_to_descent(&d, &self.g);
        let weight = memory_weight(lp.toward_memory_rate, cosine, lp.cosine_power);
        // 5. Update the good parameters and explore around them.
        for k in 0..8 {
            self.p_bar[k] += weight * d[k] + step[k];
        }
        let p = std::array::from_fn(|k| self.p_bar[k] + xi[k]);
        let prop = Proposal { p, p_bar: self.p_bar, p_mem, e_mem, cosine, memory_weight: weight, step_norm, clipped };
        self.last = Some(prop);
        prop
    }

    /// Items 8–11: learn from the stride just walked. `before` and `after`
    /// are the sensed states `s[2..5]` around it, `p` the set-points the
    /// learner believes it tried, `j_hat` the measured cost.
    pub fn learn(&mut self, before: &[f64; 4], after: &[f64; 4], p: &[f64; 8], j_hat: f64) -> Learned {
        self.learn_with(before, after, p, &[], j_hat)
    }

    /// [`Learner::learn`] with the extra inputs of the internal model
    /// (the pulse phase features when `phase_input` is on).
    pub fn learn_with(
        &mut self,
        before: &[f64; 4],
        after: &[f64; 4],
        p: &[f64; 8],
        extra: &[f64],
        j_hat: f64,
    ) -> Learned {
        let prop = self.last.expect("learn() follows propose()");
        let mut out = Learned {
            gradient: [0.0; 8],
            cost_residual: None,
            dynamics_residual: None,
            failure: None,
            memory_formed: false,
        };
        if !self.params.enabled {
            return out;
        }
        // 8. Keep the stride.
        self.window.push_with(before, p, extra, after, j_hat);
        // 9–10. Fit over the last N strides and derive the gradient.
        self.g = [0.0; 8];
        if self.stride > self.params.memory_length {
            match self.window.fit().and_then(|m| {
                let g = m.gradient(self.params.internal_model)?;
                Ok((m, g))
            }) {
                Ok((m, g)) => {
                    self.g = g;
                    out.cost_residual = Some(m.cost_residual);
                    out.dynamics_residual = Some(m.dynamics_residual);
                }
                Err(f) => out.failure = Some(f),
            }
        }
        out.gradient = self.g;
        // 11. Memory formation.
        let worse_direction = prop.cosine.is_some_and(|c| c < 0.0);
        if self.stride >= 2 && (j_hat < prop.e_mem || worse_direction) {
            self.memory.form(&self.p_bar, j_hat, &self.ctx, self.params.memory_formation_rate, self.params.memory_step);
            out.memory_formed = true;
        }
        out
    }

    /// Item 12: the context for the next stride.
    pub fn set_context(&mut self, ctx: [f64; 2]) {
        self.ctx = ctx;
    }
}

fn norm(v: &[f64; 8]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trust_region_clips_long_steps() {
        let params = LearnerParams { toward_memory_rate: 0.0, ..Default::default() };
        let mut l = Learner::new(params.clone(), [-0.35, -0.35]);
        l.g = [1000.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let p0 = l.p_bar;
        let prop = l.propose(&[0.0; 8]);
        let max = 0.25 * 0.0002 * 8f64.sqrt();
        assert!(prop.clipped);
        assert!((prop.step_norm - max).abs() < 1e-18);
        assert!((p0[0] - prop.p_bar[0] - max).abs() < 1e-15);
        // A short step is left alone.
        let mut l = Learner::new(params.clone(), [-0.35, -0.35]);
        l.g = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let prop = l.propose(&[0.0; 8]);
        assert!(!prop.clipped);
        assert!((prop.step_norm - 0.00012).abs() < 1e-18);
        // Off: the long step goes through.
        let mut l = Learner::new(LearnerParams { trust_region: 0.0, ..params }, [-0.35, -0.35]);
        l.g = [1000.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        assert!((l.propose(&[0.0; 8]).step_norm - 0.12).abs() < 1e-15);
    }

    #[test]
    fn exploration_adds_sigma_z() {
        let mut l = Learner::new(LearnerParams::default(), [-0.35, -0.35]);
        let prop = l.propose(&[1.0, -2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5]);
        assert_eq!(prop.p_bar, INITIAL_SET_POINTS);
        assert!((prop.p[0] - INITIAL_SET_POINTS[0] - 0.0002).abs() < 1e-16);
        assert!((prop.p[1] - INITIAL_SET_POINTS[1] + 0.0004).abs() < 1e-16);
        assert!((prop.p[7] - INITIAL_SET_POINTS[7] - 0.0001).abs() < 1e-16);
    }

    #[test]
    fn disabled_learner_keeps_its_set_points() {
        let mut l = Learner::new(LearnerParams { enabled: false, ..Default::default() }, [-0.35, -0.35]);
        for _ in 0..50 {
            let prop = l.propose(&[1.0; 8]);
            assert_eq!(prop.p, INITIAL_SET_POINTS);
            let out = l.learn(&[0.3, 0.0, 0.0, 0.35], &[0.3, 0.0, 0.0, 0.35], &prop.p, 0.05);
            assert_eq!(out.gradient, [0.0; 8]);
        }
    }
}
