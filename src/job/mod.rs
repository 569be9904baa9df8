//! One job: a protocol walked and learned stride by stride (docs/model.md
//! §5 with the walker of §3–§4 and the noise of §6).
//!
//! As in argmin, the parts are kept apart: the walker is the problem
//! (`model`), the learner the solver (`learner`), and [`Executor`] owns the
//! loop that steps one over the other; [`Observer`]s watch every stride
//! without either knowing: the record keeper for traces ([`Recorder`]), the
//! phase metrics of the summary (`metrics::PhaseMetrics`), and the gradient
//! check ([`GradientCheck`]), which adds its measurement to the record.

mod executor;
mod observe;
pub mod record;

use std::time::Instant;

pub use executor::Executor;
pub use observe::{GradientCheck, Observer, Probe, Recorder};
pub use record::{RecordColumn, StrideRecord, record_columns};

use crate::config::{Config, ConfigError};
use crate::learner::FitFailure;
use crate::model::{Belt, Schedule, SetPoints, StrideFall, WalkerParams};
use crate::noise::{NoiseSource, Streams};
use crate::protocol::PhaseSpan;

/// How and where a job fell (docs/model.md §9.2).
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

/// What a job did (its per-stride records are for observers to keep).
#[derive(Debug, Clone, PartialEq)]
pub struct JobResult {
    pub strides_requested: usize,
    pub strides_walked: usize,
    pub fall: Option<JobFall>,
    /// Strides whose fit failed, the first one and why.
    pub fit_failures: usize,
    pub first_fit_failure: Option<(u32, FitFailure)>,
    /// The learner's good set-points after the last stride walked.
    pub final_p_good: Option<SetPoints>,
    pub wall_seconds: f64,
}

impl JobResult {
    pub fn fell(&self) -> bool {
        self.fall.is_some()
    }

    pub fn us_per_stride(&self) -> f64 {
        if self.strides_walked == 0 { f64::NAN } else { self.wall_seconds * 1e6 / self.strides_walked as f64 }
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
        let schedule = config.protocol.schedule().map_err(|source| {
            let part = if config.protocol.knots.is_some() { "knots" } else { "phases" };
            crate::protocol::ProtocolError::Schedule { part, source }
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

    /// Runs with the job seed's independent noise streams; `observers`
    /// watch every stride.
    pub fn run(&self, seed: u64, observers: &mut [&mut dyn Observer]) -> JobResult {
        self.run_with(&mut Streams::for_levels(seed, &self.config.noise), observers)
    }

    /// Runs with draws from `source` (streams or a replay). The gradient
    /// check (`analysis.gradient_check_every`) watches first, so that the
    /// other observers see its measurement.
    pub fn run_with(&self, source: &mut dyn NoiseSource, observers: &mut [&mut dyn Observer]) -> JobResult {
        let started = Instant::now();
        let mut check = GradientCheck::new(&self.config.analysis);
        let mut exec = Executor::new(self, source);
        let mut result = JobResult {
            strides_requested: self.strides,
            strides_walked: 0,
            fall: None,
            fit_failures: 0,
            first_fit_failure: None,
            final_p_good: None,
            wall_seconds: 0.0,
        };
        for _ in 0..self.strides {
            let z = source.next_stride();
            let (mut record, failure) = match exec.step(&z) {
                Ok(stepped) => stepped,
                Err(fall) => {
                    result.fall = Some(fall);
                    break;
                }
            };
            if let Some(f) = failure {
                result.fit_failures += 1;
                result.first_fit_failure.get_or_insert((record.stride, f));
            }
            let probe = exec.probe();
            check.observe(&mut record, &probe);
            for o in observers.iter_mut() {
                o.observe(&mut record, &probe);
            }
            result.strides_walked += 1;
            result.final_p_good = Some(record.p_good);
        }
        for o in observers.iter_mut() {
            o.finish();
        }
        result.wall_seconds = started.elapsed().as_secs_f64();
        result
    }

    /// Runs with the seed's streams and keeps every stride's record.
    pub fn run_recorded(&self, seed: u64) -> (JobResult, Vec<StrideRecord>) {
        let mut rec = Recorder::every(1);
        let result = self.run(seed, &mut [&mut rec]);
        (result, rec.into_records())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_short_job_walks_and_is_deterministic() {
        let mut c = Config::default();
        c.protocol.strides = Some(60);
        let job = Job::new(c).unwrap();
        let (a, ra) = job.run_recorded(5);
        let (b, rb) = job.run_recorded(5);
        // NaN != NaN, so compare the bits through Debug.
        assert!(format!("{ra:?}") == format!("{rb:?}"));
        assert_eq!(a.strides_walked, 60);
        assert_eq!(b.strides_walked, 60);
        assert!(!a.fell());
        assert!(ra[40].gradient_norm > 0.0);
        assert_eq!(ra[29].gradient_norm, 0.0);
        assert_eq!(a.fit_failures, 0);
        assert_eq!(a.final_p_good, Some(ra[59].p_good));
    }

    #[test]
    fn zero_exploration_is_reported_as_rank_deficient() {
        let mut c = Config::default();
        c.protocol.strides = Some(45);
        c.learner.exploration_std = 0.0;
        let (r, records) = Job::new(c).unwrap().run_recorded(1);
        assert!(!r.fell());
        assert_eq!(r.fit_failures, 15);
        let (stride, why) = r.first_fit_failure.unwrap();
        assert_eq!(stride, 31);
        assert!(matches!(why, FitFailure::RankDeficient { .. }));
        assert!(records.iter().all(|x| x.gradient == [0.0; 8]));
    }
}
