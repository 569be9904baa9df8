//! One job: a protocol walked and learned stride by stride (MODEL.md §5
//! with the walker of §3–§4 and the noise of §6), with a record per stride.

use std::time::Instant;

use crate::config::{Config, ConfigError};
use crate::learner::{FitFailure, Learner};
use crate::model::steady::{Settling, steady_gradient};
use crate::model::{Belt, MidstanceState, Schedule, StrideFall, StrideSetPoints, Walker, WalkerParams};
use crate::noise::{NoiseSource, Streams};
use crate::protocol::PhaseSpan;

/// Everything about one stride a user may want to plot.
#[derive(Debug, Clone, PartialEq)]
pub struct StrideRecord {
    /// 1-based stride number.
    pub stride: u32,
    pub t_start: f64,
    pub t_end: f64,
    /// Belt speeds at the stride's start.
    pub belt1: f64,
    pub belt2: f64,
    /// `p` as tried (with exploration) and `p_bar` after its update.
    pub p_tried: [f64; 8],
    pub p_good: [f64; 8],
    /// `J` and `J_hat`.
    pub objective: f64,
    pub objective_measured: f64,
    pub energy_rate: f64,
    /// `E_step` of each step.
    pub step_energy: [f64; 2],
    /// Push-off angles actually reached, odd and even step.
    pub theta_end: [f64; 2],
    /// Step lengths `2 sin(theta_end)`, odd and even step.
    pub step_length: [f64; 2],
    /// Stance times (push-off to push-off; NaN for the first stride's odd step).
    pub stance_time: [f64; 2],
    /// Midstance-to-midstance durations.
    pub step_time: [f64; 2],
    /// Push-off (= heel-strike) times.
    pub t_pushoff: [f64; 2],
    /// Step length and step time asymmetry (MODEL.md §8).
    pub step_length_asymmetry: f64,
    pub step_time_asymmetry: f64,
    /// Midstance state before and after the stride (true, not sensed).
    pub state_before: [f64; 5],
    pub state_after: [f64; 5],
    /// Gradient estimate after this stride's model update, and its norm.
    pub gradient: [f64; 8],
    pub gradient_norm: f64,
    /// RMS residuals of the fit (NaN without a fit).
    pub cost_residual: f64,
    pub dynamics_residual: f64,
    /// The fit failed this stride (rank deficiency, singular dynamics).
    pub fit_failed: bool,
    /// Memory: prediction used, its energy, the cosine `c` (NaN where
    /// undefined) and the weight of the pull towards it.
    pub memory_control: [f64; 8],
    pub memory_energy: f64,
    pub memory_cosine: f64,
    pub memory_weight: f64,
    /// Whether the trust region cut this stride's step.
    pub trust_region_clipped: bool,
    /// The context used in this stride.
    pub context: [f64; 2],
    /// The time-periodic exoskeleton's pulse phase at the stride's first
    /// midstance, in [0, 1) (NaN without it).
    pub pulse_phase: f64,
    /// Gradient checks (`analysis.gradient_check_every`): the norm of the
    /// true steady-state gradient and its cosine with the learner's
    /// estimate (NaN on strides without a check).
    pub true_gradient_norm: f64,
    pub gradient_cosine: f64,
}

/// How and where a job fell (MODEL.md §9.2).
#[derive(Debug, Clone, PartialEq)]
pub struct JobFall {
    pub stride: u32,
    pub fall: StrideFall,
}

impl std::fmt::Display for JobFall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "fell at stride {}: {}", self.stride, self.fall)
    }
}

/// What a job did.
#[derive(Debug, Clone)]
pub struct JobResult {
    pub strides_requested: usize,
    pub records: Vec<StrideRecord>,
    pub fall: Option<JobFall>,
    /// Strides whose fit failed, the first one and why.
    pub fit_failures: usize,
    pub first_fit_failure: Option<(u32, FitFailure)>,
    pub wall_seconds: f64,
}

impl JobResult {
    pub fn strides_walked(&self) -> usize {
        self.records.len()
    }

    pub fn fell(&self) -> bool {
        self.fall.is_some()
    }

    pub fn us_per_stride(&self) -> f64 {
        if self.records.is_empty() { f64::NAN } else { self.wall_seconds * 1e6 / self.records.len() as f64 }
    }
}

/// A job ready to run: a validated configuration and what it implies.
#[derive(Debug, Clone)]
pub struct Job {
    pub config: Config,
    pub schedule: Schedule,
    pub walker: WalkerParams,
    pub strides: usize,
    pub fast_belt: Belt,
    pub phases: Vec<PhaseSpan>,
}

impl Job {
    pub fn new(config: Config) -> Result<Job, ConfigError> {
        config.validate()?;
        let schedule = config.protocol.schedule().map_err(|e| ConfigError::Invalid {
            path: "protocol".into(),
            value: config.protocol.name.clone(),
            message: e.to_string(),
        })?;
        Ok(Job {
            strides: config.protocol.strides(&schedule),
            fast_belt: config.protocol.fast_belt(),
            phases: config.protocol.spans(),
            walker: config.walker_params(),
            schedule,
            config,
        })
    }

    /// Runs with the job seed's independent noise streams.
    pub fn run(&self, seed: u64) -> JobResult {
        self.run_with(&mut Streams::new(seed))
    }

    /// Runs with draws from `source` (streams or a replay).
    pub fn run_with(&self, source: &mut dyn NoiseSource) -> JobResult {
        let started = Instant::now();
        let cfg = &self.config;
        let noise = &cfg.noise;
        let walker = Walker { schedule: &self.schedule, params: &self.walker };
        let ctx0 = [self.schedule.speed(Belt::One, 0.0), self.schedule.speed(Belt::Two, 0.0)];
        let mut learner = Learner::new(cfg.learner.clone(), ctx0);
        let mut state = cfg.initial_state();
        let mut t = 0.0;
        let z0 = source.initial_state();
        let mut sensed = sense(&state, noise.state, &z0);
        let mut records = Vec::with_capacity(self.strides);
        let mut fall = None;
        let mut fit_failures = 0;
        let mut first_fit_failure = None;
        let mut last_pushoff = f64::NAN;
        for i in 1..=self.strides {
            let stride = i as u32;
            let z = source.next_stride();
            let context = learner.context();
            let prop = learner.propose(&z.exploration);
            // Unresolved motor noise: the body executes p + eta.
            let executed: [f64; 8] = std::array::from_fn(|k| prop.p[k] + noise.motor_unresolved * z.motor[k]);
            let velocity = [noise.velocity * z.velocity[0], noise.velocity * z.velocity[1]];
            let out = match walker.stride(&state, t, &StrideSetPoints::from_learned(&executed), velocity) {
                Ok(o) => o,
                Err(f) => {
                    fall = Some(JobFall { stride, fall: f });
                    break;
                }
            };
            let j_hat = out.objective * (1.0 + noise.energy_multiplicative * z.energy_multiplicative)
                + noise.energy_additive * z.energy_additive;
            let after = out.state();
            let sensed_after = sense(&after, noise.state, &z.state);
            // The pulse clock runs from its start time; the record keeps its
            // phase where the pulse acts, the learner's phase input always
            // (a clock stopped outside the pulse would make its columns
            // constant, and the regression rank-deficient).
            let pulse = &self.walker.periodic_exo;
            let acting = pulse.is_on() && t >= pulse.start_time && self.walker.switches.exo_allowed(t);
            let pulse_phase = if acting { pulse.phase(t) } else { f64::NAN };
            let features = if cfg.learner.phase_input {
                let angle = std::f64::consts::TAU * pulse.phase(t);
                vec![angle.cos(), angle.sin()]
            } else {
                Vec::new()
            };
            let learned = learner.learn_with(&sensed, &sensed_after, &prop.p, &features, j_hat);
            if let Some(f) = learned.failure {
                fit_failures += 1;
                first_fit_failure.get_or_insert((stride, f));
            }
            let t_end = out.t_end();
            let (true_gradient_norm, gradient_cosine) =
                self.gradient_check(i, &after, t_end, &prop.p_bar, &learned.gradient);
            let c = noise.context_level();
            learner.set_context([
                self.schedule.speed(Belt::One, t_end) * (1.0 + c * z.context[0]),
                self.schedule.speed(Belt::Two, t_end) * (1.0 + c * z.context[1]),
            ]);

            let stance_time = [out.odd.t_pushoff - last_pushoff, out.even.t_pushoff - out.odd.t_pushoff];
            let step_length = [out.odd.step_length, out.even.step_length];
            let (sla, sta) = asymmetries(self.fast_belt, step_length, stance_time);
            let g = learned.gradient;
            records.push(StrideRecord {
                stride,
                t_start: t,
                t_end,
                belt1: self.schedule.speed(Belt::One, t),
                belt2: self.schedule.speed(Belt::Two, t),
                p_tried: prop.p,
                p_good: prop.p_bar,
                objective: out.objective,
                objective_measured: j_hat,
                energy_rate: out.energy_rate,
                step_energy: [out.odd.energy, out.even.energy],
                theta_end: [out.odd.theta_end, out.even.theta_end],
                step_length,
                stance_time,
                step_time: [out.odd.duration(), out.even.duration()],
                t_pushoff: [out.odd.t_pushoff, out.even.t_pushoff],
                step_length_asymmetry: sla,
                step_time_asymmetry: sta,
                state_before: state.to_array(),
                state_after: after.to_array(),
                gradient: g,
                gradient_norm: g.iter().map(|x| x * x).sum::<f64>().sqrt(),
                cost_residual: learned.cost_residual.unwrap_or(f64::NAN),
                dynamics_residual: learned.dynamics_residual.unwrap_or(f64::NAN),
                fit_failed: learned.failure.is_some(),
                memory_control: prop.p_mem,
                memory_energy: prop.e_mem,
                memory_cosine: prop.cosine.unwrap_or(f64::NAN),
                memory_weight: prop.memory_weight,
                trust_region_clipped: prop.clipped,
                context,
                pulse_phase,
                true_gradient_norm,
                gradient_cosine,
            });
            last_pushoff = out.even.t_pushoff;
            state = after;
            sensed = sensed_after;
            t = t_end;
        }
        JobResult {
            strides_requested: self.strides,
            records,
            fall,
            fit_failures,
            first_fit_failure,
            wall_seconds: started.elapsed().as_secs_f64(),
        }
    }
}

impl Job {
    /// On strides `analysis.gradient_check_every` asks for: the norm of the
    /// true gradient of the steady-state cost at `p_bar` (central
    /// differences, noise-free, belts held at their current speeds, starting
    /// from the current state) and its cosine with the learner's `g`.
    fn gradient_check(
        &self,
        stride: usize,
        state: &MidstanceState,
        t: f64,
        p_bar: &[f64; 8],
        g: &[f64; 8],
    ) -> (f64, f64) {
        let a = &self.config.analysis;
        if a.gradient_check_every == 0 || !stride.is_multiple_of(a.gradient_check_every) {
            return (f64::NAN, f64::NAN);
        }
        let speeds = [self.schedule.speed(Belt::One, t), self.schedule.speed(Belt::Two, t)];
        let how = Settling { settle: a.settle_strides, average: a.average_strides };
        match steady_gradient(&self.walker, speeds, p_bar, state, t, a.gradient_check_step, how) {
            Ok(truth) => {
                let norm = |v: &[f64; 8]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
                let (nt, ng) = (norm(&truth), norm(g));
                let dot: f64 = truth.iter().zip(g).map(|(a, b)| a * b).sum();
                (nt, if nt > 0.0 && ng > 0.0 { dot / (nt * ng) } else { f64::NAN })
            }
            Err(_) => (f64::NAN, f64::NAN),
        }
    }
}

/// The states the learner regresses on, `s[2..5]`, with sensory noise.
fn sense(s: &MidstanceState, level: f64, z: &[f64; 4]) -> [f64; 4] {
    [s.theta_dot + level * z[0], s.y_foot + level * z[1], s.sum_y + level * z[2], s.v_swing + level * z[3]]
}

/// Step length and step time asymmetry of a stride (MODEL.md §8), given
/// the odd and even step's lengths and stance times.
pub fn asymmetries(fast: Belt, step_length: [f64; 2], stance_time: [f64; 2]) -> (f64, f64) {
    // With belt 1 fast the odd step lands on the slow belt (D_slow) while its
    // stance is on the fast belt (T_fast); the even step gives D_fast, T_slow.
    let (d_fast, d_slow, t_fast, t_slow) = match fast {
        Belt::One => (step_length[1], step_length[0], stance_time[0], stance_time[1]),
        Belt::Two => (step_length[0], step_length[1], stance_time[1], stance_time[0]),
    };
    ((d_fast - d_slow) / (d_fast + d_slow), (t_slow - t_fast) / (t_slow + t_fast))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn asymmetry_signs() {
        // Belt 1 fast: a longer even step (landing on the fast belt) is positive.
        let (sla, sta) = asymmetries(Belt::One, [0.6, 0.7], [0.9, 1.1]);
        assert!((sla - 0.1 / 1.3).abs() < 1e-15);
        assert!((sta - 0.2 / 2.0).abs() < 1e-15);
        let (sla2, sta2) = asymmetries(Belt::Two, [0.7, 0.6], [1.1, 0.9]);
        assert!((sla2 - sla).abs() < 1e-15 && (sta2 - sta).abs() < 1e-15);
    }

    #[test]
    fn a_short_job_walks_and_is_deterministic() {
        let mut c = Config::default();
        c.protocol.strides = Some(60);
        let job = Job::new(c).unwrap();
        let a = job.run(5);
        let b = job.run(5);
        // NaN != NaN, so compare the bits through Debug.
        assert!(format!("{:?}", a.records) == format!("{:?}", b.records));
        assert_eq!(a.strides_walked(), 60);
        assert!(!a.fell());
        assert!(a.records[40].gradient_norm > 0.0);
        assert_eq!(a.records[29].gradient_norm, 0.0);
        assert_eq!(a.fit_failures, 0);
    }

    #[test]
    fn zero_exploration_is_reported_as_rank_deficient() {
        let mut c = Config::default();
        c.protocol.strides = Some(45);
        c.learner.exploration_std = 0.0;
        let r = Job::new(c).unwrap().run(1);
        assert!(!r.fell());
        assert_eq!(r.fit_failures, 15);
        let (stride, why) = r.first_fit_failure.unwrap();
        assert_eq!(stride, 31);
        assert!(matches!(why, FitFailure::RankDeficient { .. }));
        assert!(r.records.iter().all(|x| x.gradient == [0.0; 8]));
    }
}
