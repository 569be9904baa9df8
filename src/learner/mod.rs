//! The exploration-based learner of docs/model.md §5: each stride it
//! explores around the set-points it considers good, fits a linear model of
//! the stride-to-stride dynamics and cost over the last `N` strides, and
//! steps down the steady-state gradient of that model; a context memory
//! pulls it towards what was good before at the same belt speeds.
//!
//! The learner is a solver over the walker "problem": [`Learner::propose`]
//! says what to try, [`Learner::learn`] takes what the body reported back
//! for that proposal. It knows nothing of physics, files or sweeps.

pub mod adaptive;
pub mod estimator;
pub mod horizon;
pub mod lsq;
pub mod memory;
pub mod nlms;
pub mod rls;
pub mod updating;

use serde::{Deserialize, Serialize};

pub use estimator::{InternalModel, ModelUpdate, NlmsPreconditioner};
pub use horizon::{MAX_GRADIENT_HORIZON, horizon_gradient};
pub use lsq::{FitFailure, LeastSquares, LinearModel, Window};
pub use memory::{Memory, cosine_to_descent, memory_weight};

use crate::model::{INITIAL_SET_POINTS, SetPoints};
use crate::validate::{Checks, Invalid, Rule};

/// The learner's settings (docs/model.md §5), defaults the reference's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearnerParams {
    /// Off: the set-points stay at their initial values, no exploration.
    pub enabled: bool,
    /// `alpha`.
    pub learning_rate: f64,
    /// `sigma`: exploration per parameter.
    pub exploration_std: f64,
    /// `N`: strides in the regression window (at least the regression's
    /// column count, [`LearnerParams::min_memory_length`]).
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
    /// Initial `p` (and memory `c0`): tied walking at speed 0.35 (docs/model.md §2).
    pub initial_set_points: SetPoints,
    /// The internal model also takes the time-periodic exoskeleton's pulse
    /// phase at the stride's first midstance as an input (its cosine and
    /// sine, two more regression columns; docs/model.md §7).
    pub phase_input: bool,
    /// Solve the least squares of item 9 by a QR of the whole window every
    /// stride (the reference path) instead of updating a factor as the
    /// window slides (the default, several times faster; the two agree to
    /// about 1e-10 per fit, see `learner::updating`).
    pub direct_least_squares: bool,
    /// Seed variant `K`: the gradient of the mean predicted cost over the
    /// next `K` strides (docs/model.md §5.8); 0 is the steady state.
    ///
    /// This and the variant settings below are written out only where they
    /// differ from the reference's, so that a configuration that leaves them
    /// alone keeps its text and identity (they are settable by path all the
    /// same: `config::OPTIONAL_PATHS`).
    #[serde(skip_serializing_if = "is_zero")]
    pub gradient_horizon: usize,
    /// Seed variant: how the internal model is updated (docs/model.md §5.9).
    #[serde(skip_serializing_if = "is_window")]
    pub model_update: ModelUpdate,
    /// `lambda`: RLS's forgetting factor, and the forgetting of the NLMS
    /// filter's means and variances (docs/model.md §5.9).
    #[serde(skip_serializing_if = "is_default_forgetting")]
    pub forgetting: f64,
    /// `mu`: the NLMS step (docs/model.md §5.9).
    #[serde(skip_serializing_if = "is_default_nlms_step")]
    pub nlms_step: f64,
    /// How the NLMS step is scaled: per column (the default) or by the whole
    /// covariance (docs/model.md §5.9).
    #[serde(skip_serializing_if = "is_diagonal")]
    pub nlms_preconditioner: NlmsPreconditioner,
    /// Seed variant: turn the learning rate down when the internal model
    /// predicts badly (docs/model.md §5.10).
    #[serde(skip_serializing_if = "is_false")]
    pub adaptive_rate: bool,
    /// The prediction residual at which the adaptive rate halves the step.
    #[serde(skip_serializing_if = "is_default_adaptive_scale")]
    pub adaptive_scale: f64,
}

/// The reference's forgetting factor `1 - 1/30` and NLMS step (§5.9).
const DEFAULT_FORGETTING: f64 = 1.0 - 1.0 / 30.0;
const DEFAULT_NLMS_STEP: f64 = 0.4;

fn is_zero(k: &usize) -> bool {
    *k == 0
}
fn is_window(m: &ModelUpdate) -> bool {
    *m == ModelUpdate::Window
}
fn is_diagonal(p: &NlmsPreconditioner) -> bool {
    *p == NlmsPreconditioner::Diagonal
}
fn is_default_forgetting(x: &f64) -> bool {
    *x == DEFAULT_FORGETTING
}
fn is_default_nlms_step(x: &f64) -> bool {
    *x == DEFAULT_NLMS_STEP
}
fn is_false(b: &bool) -> bool {
    !*b
}
fn is_default_adaptive_scale(x: &f64) -> bool {
    *x == adaptive::DEFAULT_SCALE
}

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
            gradient_horizon: 0,
            model_update: ModelUpdate::Window,
            forgetting: DEFAULT_FORGETTING,
            nlms_step: DEFAULT_NLMS_STEP,
            nlms_preconditioner: NlmsPreconditioner::Diagonal,
            adaptive_rate: false,
            adaptive_scale: adaptive::DEFAULT_SCALE,
        }
    }
}

/// Longest regression window accepted.
pub const MAX_MEMORY_LENGTH: usize = 100_000;

impl LearnerParams {
    /// Exogenous inputs of the internal model besides `(s, p)`.
    pub fn extra_inputs(&self) -> usize {
        if self.phase_input { lsq::MAX_EXTRA } else { 0 }
    }

    /// The shortest window `N`: the regression's column count (13, the
    /// intercept included, and the extra inputs).
    pub fn min_memory_length(&self) -> usize {
        lsq::REGRESSORS + 1 + self.extra_inputs()
    }

    /// Checks every setting's range; the error names `prefix.key`.
    pub fn validate(&self, prefix: &str) -> Result<(), Invalid> {
        let mut c = Checks::new(prefix);
        c.non_negative("learning_rate", self.learning_rate);
        c.non_negative("exploration_std", self.exploration_std);
        let columns = self.min_memory_length();
        let n = self.memory_length;
        c.require(n >= columns, "memory_length", n, Rule::MemoryShorterThanRegression { columns });
        c.require(n <= MAX_MEMORY_LENGTH, "memory_length", n, Rule::AtMost { max: MAX_MEMORY_LENGTH as u64 });
        c.unit_interval("toward_memory_rate", self.toward_memory_rate);
        c.non_negative("memory_formation_rate", self.memory_formation_rate);
        c.non_negative("cosine_power", self.cosine_power);
        c.non_negative("trust_region", self.trust_region);
        let beta = self.momentum;
        c.require((0.0..1.0).contains(&beta), "momentum", beta, Rule::HalfOpenUnitInterval);
        c.positive("memory_step", self.memory_step);
        c.finite("memory_energy", self.memory_energy);
        for (i, x) in self.memory_context.iter().enumerate() {
            c.finite(&format!("memory_context.{i}"), *x);
        }
        for (i, x) in self.initial_set_points.iter().enumerate() {
            c.finite(&format!("initial_set_points.{i}"), *x);
        }
        let k = self.gradient_horizon;
        c.require(k <= MAX_GRADIENT_HORIZON, "gradient_horizon", k, Rule::AtMost { max: MAX_GRADIENT_HORIZON as u64 });
        let lambda = self.forgetting;
        c.require(lambda > 0.0 && lambda <= 1.0, "forgetting", lambda, Rule::LeftOpenUnitInterval);
        let mu = self.nlms_step;
        c.require(mu > 0.0 && mu < 2.0, "nlms_step", mu, Rule::NlmsStep);
        c.positive("adaptive_scale", self.adaptive_scale);
        c.result()
    }
}

/// What the learner decided at the start of a stride (items 1–5).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Proposal {
    /// `p = p_good + xi`: the set-points to try.
    pub p: SetPoints,
    /// `p_good` (the "considered good" set-points, `p_bar` in the paper)
    /// after its update.
    pub p_good: SetPoints,
    /// Memory prediction `p_mem` and `E_mem` for the current context.
    pub p_mem: SetPoints,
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

/// What the body reported for a proposal (item 8): the sensed states
/// `s[2..5]` before and after the stride, the extra inputs of the internal
/// model (the pulse phase features with `phase_input`), and the measured
/// cost `J_hat` (item 7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation<'a> {
    pub before: &'a [f64; 4],
    pub after: &'a [f64; 4],
    pub extra: &'a [f64],
    pub j_hat: f64,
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
    p_good: SetPoints,
    g: [f64; 8],
    /// Momentum's running gradient `q` (the seed variant).
    q: [f64; 8],
    memory: Memory,
    model: InternalModel,
    /// The factor of the adaptive rate for the coming step (1 when off).
    rate_factor: f64,
    ctx: [f64; 2],
    stride: usize,
}

impl Learner {
    /// A learner at its initial state; `ctx` is the initial context
    /// `(v_1(0), v_2(0))`.
    pub fn new(params: LearnerParams, ctx: [f64; 2]) -> Self {
        let p0 = params.initial_set_points;
        Learner {
            memory: Memory::new(p0, params.memory_context, params.memory_energy),
            model: InternalModel::new(
                params.model_update,
                params.memory_length,
                params.forgetting,
                (params.nlms_step, params.nlms_preconditioner),
                params.extra_inputs(),
                if params.direct_least_squares { LeastSquares::Direct } else { LeastSquares::Updating },
            ),
            rate_factor: 1.0,
            p_good: p0,
            g: [0.0; 8],
            q: [0.0; 8],
            ctx,
            stride: 0,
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
            let p = self.p_good;
            let (cosine, memory_weight, step_norm, clipped) = (None, 0.0, 0.0, false);
            return Proposal { p, p_good: p, p_mem, e_mem, cosine, memory_weight, step_norm, clipped };
        }
        // 1. Exploration.
        let xi: [f64; 8] = std::array::from_fn(|k| lp.exploration_std * z[k]);
        let (kappa, power) = (lp.toward_memory_rate, lp.cosine_power);
        // 2. Gradient step, with momentum (seed variant) and trust region.
        let (step, step_norm, clipped) = self.gradient_step();
        // 3–4. Memory prediction and the weight of the pull towards it.
        let d: [f64; 8] = std::array::from_fn(|k| p_mem[k] - self.p_good[k]);
        let cosine = cosine_to_descent(&d, &self.g);
        let weight = memory_weight(kappa, cosine, power);
        // 5. Update the good parameters and explore around them.
        for k in 0..8 {
            self.p_good[k] += weight * d[k] + step[k];
        }
        let p = SetPoints::from_fn(|k| self.p_good[k] + xi[k]);
        Proposal { p, p_good: self.p_good, p_mem, e_mem, cosine, memory_weight: weight, step_norm, clipped }
    }

    /// Item 2: `step = -alpha q` with `q = beta q + (1 - beta) g`, cut to
    /// the trust region's radius `r sigma sqrt(8)` when it is on, then
    /// scaled by the adaptive rate's factor when that is on (docs/model.md
    /// §5.10); returns the step, its length and whether it was cut.
    fn gradient_step(&mut self) -> ([f64; 8], f64, bool) {
        let lp = &self.params;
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
                (step_norm, clipped) = (max, true);
            }
        }
        if lp.adaptive_rate {
            step.iter_mut().for_each(|s| *s *= self.rate_factor);
            step_norm *= self.rate_factor;
        }
        (step, step_norm, clipped)
    }

    /// Item 10: the gradient of the fitted model, steady-state or over the
    /// horizon `K` (docs/model.md §5.8); without the internal model `H^T`.
    fn gradient_of(&self, m: &LinearModel) -> Result<[f64; 8], FitFailure> {
        let (internal, horizon) = (self.params.internal_model, self.params.gradient_horizon);
        if internal && horizon > 0 { horizon_gradient(m, horizon) } else { m.gradient(internal) }
    }

    /// Items 8–11: learn from the stride walked with `prop`'s set-points
    /// (the learner records `prop.p`, whatever the body executed).
    pub fn learn(&mut self, prop: &Proposal, seen: &Observation) -> Learned {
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
        self.model.push_with(seen.before, &prop.p, seen.extra, seen.after, seen.j_hat);
        // 9–10. Fit over the last N strides and derive the gradient.
        self.g = [0.0; 8];
        if self.stride > self.params.memory_length {
            match self.model.fit().and_then(|m| Ok((self.gradient_of(&m)?, m))) {
                Ok((g, m)) => {
                    self.g = g;
                    self.rate_factor = adaptive::rate_factor(m.cost_residual, self.params.adaptive_scale);
                    out.cost_residual = Some(m.cost_residual);
                    out.dynamics_residual = Some(m.dynamics_residual);
                }
                Err(f) => out.failure = Some(f),
            }
        }
        out.gradient = self.g;
        // 11. Memory formation.
        let worse_direction = prop.cosine.is_some_and(|c| c < 0.0);
        if self.stride >= 2 && (seen.j_hat < prop.e_mem || worse_direction) {
            let (mu, h) = (self.params.memory_formation_rate, self.params.memory_step);
            self.memory.form(&self.p_good, seen.j_hat, &self.ctx, mu, h);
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
        let p0 = l.p_good;
        let prop = l.propose(&[0.0; 8]);
        let max = 0.25 * 0.0002 * 8f64.sqrt();
        assert!(prop.clipped);
        assert!((prop.step_norm - max).abs() < 1e-18);
        assert!((p0[0] - prop.p_good[0] - max).abs() < 1e-15);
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
        assert_eq!(prop.p_good, INITIAL_SET_POINTS);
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
            let s = [0.3, 0.0, 0.0, 0.35];
            let out = l.learn(&prop, &Observation { before: &s, after: &s, extra: &[], j_hat: 0.05 });
            assert_eq!(out.gradient, [0.0; 8]);
        }
    }
}
