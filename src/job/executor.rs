//! The loop of one job (docs/model.md §5, items 1–12): the learner proposes
//! set-points, the body executes them (with unresolved motor noise) on the
//! walker, the learner learns from what its senses report.

use super::record::StrideRecord;
use super::{Job, JobFall, Probe};
use crate::learner::{FitFailure, Learner, Observation};
use crate::model::{MidstanceState, StrideGait, StrideSetPoints, Walker};
use crate::noise::{NoiseSource, StrideDraws};

/// Steps the learner over the walker, one stride at a time.
pub struct Executor<'a> {
    job: &'a Job,
    walker: Walker<'a>,
    learner: Learner,
    /// The true midstance state, and the learner's sensed `s[2..5]` of it.
    state: MidstanceState,
    sensed: [f64; 4],
    t: f64,
    /// The last push-off time (NaN before the first stride), for stance times.
    last_pushoff: f64,
    stride: u32,
    /// The belts' speeds at `t`.
    speeds: [f64; 2],
}

impl<'a> Executor<'a> {
    /// At the job's initial state; takes the sensed initial state's draws
    /// from `source`.
    pub fn new(job: &'a Job, source: &mut dyn NoiseSource) -> Self {
        let ctx0 = job.schedule.speeds_at(0.0);
        let state = job.config.initial_state();
        let sensed = job.config.noise.sensed_state(&state, &source.initial_state());
        Executor {
            job,
            walker: Walker { schedule: &job.schedule, params: &job.walker },
            learner: Learner::new(job.config.learner.clone(), ctx0),
            state,
            sensed,
            t: 0.0,
            last_pushoff: f64::NAN,
            stride: 0,
            speeds: ctx0,
        }
    }

    /// What observers may look at after a stride.
    pub fn probe(&self) -> Probe<'_> {
        Probe { walker: &self.job.walker, schedule: &self.job.schedule, state: &self.state }
    }

    /// The pulse clock's phase where the periodic exoskeleton acts (NaN
    /// elsewhere), and the internal model's phase inputs. The learner's
    /// inputs follow the clock always: a clock stopped outside the pulse
    /// would make its columns constant, and the regression rank-deficient.
    fn pulse(&self) -> (f64, Vec<f64>) {
        let pulse = &self.job.walker.periodic_exo;
        let t = self.t;
        let acting = pulse.is_on() && t >= pulse.start_time && self.job.walker.switches.exo_allowed(t);
        let phase = if acting { pulse.phase(t) } else { f64::NAN };
        let features = if self.job.config.learner.phase_input {
            let angle = std::f64::consts::TAU * pulse.phase(t);
            let (sin, cos) = crate::math::sin_cos(angle);
            vec![cos, sin]
        } else {
            Vec::new()
        };
        (phase, features)
    }

    /// One stride with the draws `z`: its record and, if the learner's fit
    /// failed, why; or the fall that ended the job.
    pub fn step(&mut self, z: &StrideDraws) -> Result<(StrideRecord, Option<FitFailure>), JobFall> {
        self.stride += 1;
        let noise = &self.job.config.noise;
        let schedule = &self.job.schedule;
        let context = self.learner.context();
        let prop = self.learner.propose(&z.exploration);
        let executed = noise.executed(&prop.p, z);
        let out = self
            .walker
            .stride(&self.state, self.t, &StrideSetPoints::from(&executed), noise.velocity(z))
            .map_err(|fall| JobFall { stride: self.stride, fall })?;
        let j_hat = noise.measured_cost(out.objective, z);
        let after = out.state();
        let sensed_after = noise.sensed_state(&after, &z.state);
        let (pulse_phase, extra) = self.pulse();
        let seen = Observation { before: &self.sensed, after: &sensed_after, extra: &extra, j_hat };
        let learned = self.learner.learn(&prop, &seen);
        let t_end = out.t_end();
        let speeds_end = schedule.speeds_at(t_end);
        self.learner.set_context(noise.sensed_context(speeds_end, z));
        let gait = StrideGait::of(&out, self.last_pushoff, self.job.fast_belt);
        let g = learned.gradient;
        let record = StrideRecord {
            stride: self.stride,
            t_start: self.t,
            t_end,
            belt1: self.speeds[0],
            belt2: self.speeds[1],
            p_tried: prop.p,
            p_good: prop.p_good,
            objective: out.objective,
            objective_measured: j_hat,
            energy_rate: out.energy_rate,
            step_energy: [out.odd.energy, out.even.energy],
            theta_end: [out.odd.theta_end, out.even.theta_end],
            step_length: gait.step_length,
            stance_time: gait.stance_time,
            step_time: [out.odd.duration(), out.even.duration()],
            t_pushoff: [out.odd.t_pushoff, out.even.t_pushoff],
            step_length_asymmetry: gait.step_length_asymmetry,
            step_time_asymmetry: gait.step_time_asymmetry,
            state_before: self.state.to_array(),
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
            true_gradient_norm: f64::NAN,
            gradient_cosine: f64::NAN,
        };
        self.last_pushoff = out.even.t_pushoff;
        self.state = after;
        self.sensed = sensed_after;
        self.t = t_end;
        self.speeds = speeds_end;
        Ok((record, learned.failure))
    }
}
