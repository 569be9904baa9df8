//! The locomotor model as the sweep engine sees it: one job's configuration
//! from its swept values, and the columns of its summary row (MODEL.md §8
//! metrics per phase, after-effects, energy reduction, adaptation time
//! constant, final set-points).

use crate::config::Config;
use crate::export::trace::{CONFIG_KEY, trace_table};
use crate::job::{Job, JobResult};
use crate::metrics::{fit_exponential, phase_summaries};
use crate::protocol::PhaseSpan;
use crate::sweep::{Cell, ColumnKind, ColumnSpec, Estimate, JobOutput, JobSpec, Model, ModelError, Status};

/// Names of the per-phase metrics of the summary: the column of metric `m`
/// of phase `label` is `label.m` ([`phase_column`]).
pub mod metric {
    pub const ENERGY_EARLY: &str = "energy_early";
    pub const ENERGY_LATE: &str = "energy_late";
    pub const SLA_EARLY: &str = "sla_early";
    pub const SLA_LATE: &str = "sla_late";
    pub const STA_EARLY: &str = "sta_early";
    pub const STA_LATE: &str = "sta_late";
    pub const SLA_AFTEREFFECT: &str = "sla_aftereffect";
    pub const STA_AFTEREFFECT: &str = "sta_aftereffect";
    pub const ENERGY_REDUCTION: &str = "energy_reduction";
    pub const ENERGY_REDUCTION_REL: &str = "energy_reduction_rel";
    pub const SLA_TAU: &str = "sla_tau";
    pub const SLA_TAU_R2: &str = "sla_tau_r2";
    pub const GRADIENT_COSINE: &str = "gradient_cosine";
    pub const PULSE_LOCKING: &str = "pulse_locking";
}

/// The summary column of `metric` in the phase labelled `phase`.
pub fn phase_column(phase: &str, metric: &str) -> String {
    format!("{phase}.{metric}")
}

/// The biped, its learner and a protocol, from a resolved base configuration.
#[derive(Debug, Clone)]
pub struct BipedModel {
    pub base: Config,
    phases: Vec<PhaseSpan>,
    /// Number of result columns (error rows fill that many nulls).
    width: usize,
}

/// Role of a phase in the summary.
fn split_phases(phases: &[PhaseSpan]) -> Vec<bool> {
    phases.iter().map(|p| p.is_split()).collect()
}

impl BipedModel {
    pub fn new(base: Config) -> Result<Self, crate::config::ConfigError> {
        base.validate()?;
        let job = Job::new(base.clone())?;
        let mut m = BipedModel { phases: job.phases, base, width: 0 };
        m.width = m.columns().len();
        Ok(m)
    }

    /// The configuration of one job: the base with the job's assignments.
    pub fn config_for(&self, job: &JobSpec) -> Result<Config, String> {
        let mut c = self.base.clone();
        c.set_many(&job.assignments).map_err(|e| e.to_string())?;
        Ok(c)
    }

    /// For a tied phase after a split: the last tied phase before the first split (the baseline).
    fn baseline_index(&self) -> Option<usize> {
        let first_split = self.phases.iter().position(|p| p.is_split())?;
        (0..first_split).rev().find(|&i| !self.phases[i].is_split())
    }

    fn aftereffect_phases(&self) -> Vec<usize> {
        (1..self.phases.len()).filter(|&i| !self.phases[i].is_split() && self.phases[i - 1].is_split()).collect()
    }

    fn values(&self, job: &Job, result: &JobResult) -> Vec<Cell> {
        let f = |x: f64| Cell::F64(x);
        let mut v = vec![
            Cell::Bool(result.fell()),
            Cell::I64(result.strides_walked() as i64),
            Cell::I64(result.strides_requested as i64),
            Cell::I64(result.fit_failures as i64),
            result.first_fit_failure.map_or(Cell::Null, |(s, _)| Cell::I64(s as i64)),
        ];
        let sums = phase_summaries(&result.records, &job.phases);
        for s in &sums {
            v.extend([
                f(s.early.energy_rate),
                f(s.late.energy_rate),
                f(s.early.step_length_asymmetry),
                f(s.late.step_length_asymmetry),
                f(s.early.step_time_asymmetry),
                f(s.late.step_time_asymmetry),
            ]);
        }
        let base = self.baseline_index().map(|i| &sums[i]);
        for i in self.aftereffect_phases() {
            let (sla, sta) = match base {
                Some(b) => (
                    sums[i].early.step_length_asymmetry - b.late.step_length_asymmetry,
                    sums[i].early.step_time_asymmetry - b.late.step_time_asymmetry,
                ),
                None => (sums[i].early.step_length_asymmetry, sums[i].early.step_time_asymmetry),
            };
            v.extend([f(sla), f(sta)]);
        }
        for (i, split) in split_phases(&job.phases).into_iter().enumerate() {
            if !split {
                continue;
            }
            let s = &sums[i];
            let reduction = s.early.energy_rate - s.late.energy_rate;
            let p = &job.phases[i];
            let sla: Vec<f64> = result
                .records
                .iter()
                .filter(|r| r.t_start >= p.ramp_end && r.t_start < p.end)
                .map(|r| r.step_length_asymmetry)
                .collect();
            let fit = fit_exponential(&sla);
            v.extend([
                f(reduction),
                f(reduction / s.early.energy_rate),
                f(fit.map_or(f64::NAN, |x| x.tau)),
                f(fit.map_or(f64::NAN, |x| x.r2)),
            ]);
        }
        let extras = crate::metrics::phase_extras(&result.records, &job.phases);
        v.extend(extras.iter().map(|e| f(e.0)));
        v.extend(extras.iter().map(|e| f(e.1)));
        let last = result.records.last();
        for k in 0..8 {
            v.push(f(last.map_or(f64::NAN, |r| r.p_good[k])));
        }
        v
    }
}

impl Model for BipedModel {
    fn canonical(&self, path: &str, value: &toml::Value) -> Result<toml::Value, ModelError> {
        let mut c = self.base.clone();
        c.set(path, value.clone())?;
        Ok(c.get(path).ok_or(crate::paths::PathError::NotNumberOrBooleanSetting)?)
    }

    fn base_value(&self, path: &str) -> Option<toml::Value> {
        self.base.get(path)
    }

    fn columns(&self) -> Vec<ColumnSpec> {
        let mut c = vec![
            ColumnSpec::new("fell", ColumnKind::Bool),
            ColumnSpec::new("strides", ColumnKind::I64),
            ColumnSpec::new("strides_requested", ColumnKind::I64),
            ColumnSpec::new("fit_failures", ColumnKind::I64),
            ColumnSpec::new("first_fit_failure_stride", ColumnKind::I64),
        ];
        for p in &self.phases {
            for m in [
                metric::ENERGY_EARLY,
                metric::ENERGY_LATE,
                metric::SLA_EARLY,
                metric::SLA_LATE,
                metric::STA_EARLY,
                metric::STA_LATE,
            ] {
                c.push(ColumnSpec::new(phase_column(&p.label, m), ColumnKind::F64));
            }
        }
        for i in self.aftereffect_phases() {
            for m in [metric::SLA_AFTEREFFECT, metric::STA_AFTEREFFECT] {
                c.push(ColumnSpec::new(phase_column(&self.phases[i].label, m), ColumnKind::F64));
            }
        }
        for p in self.phases.iter().filter(|p| p.is_split()) {
            for m in [metric::ENERGY_REDUCTION, metric::ENERGY_REDUCTION_REL, metric::SLA_TAU, metric::SLA_TAU_R2] {
                c.push(ColumnSpec::new(phase_column(&p.label, m), ColumnKind::F64));
            }
        }
        // Null unless gradient checks are on / the periodic exoskeleton acts.
        for p in &self.phases {
            c.push(ColumnSpec::new(phase_column(&p.label, metric::GRADIENT_COSINE), ColumnKind::F64));
        }
        for p in &self.phases {
            c.push(ColumnSpec::new(phase_column(&p.label, metric::PULSE_LOCKING), ColumnKind::F64));
        }
        for k in 1..=8 {
            c.push(ColumnSpec::new(format!("p_final_{k}"), ColumnKind::F64));
        }
        c
    }

    fn run(&self, spec: &JobSpec, trace_every: Option<usize>) -> JobOutput {
        let columns = self.width;
        let config = match self.config_for(spec) {
            Ok(c) => c,
            Err(e) => return JobOutput::error(e, columns),
        };
        let job = match Job::new(config) {
            Ok(j) => j,
            Err(e) => return JobOutput::error(e.to_string(), columns),
        };
        let result = job.run(spec.seed);
        let (status, status_stride, reason) = match &result.fall {
            Some(f) => (Status::Fell, Some(f.stride as i64), f.fall.to_string()),
            None => (Status::Ok, None, String::new()),
        };
        let trace = trace_every.map(|k| {
            let kept: Vec<_> = result
                .records
                .iter()
                .enumerate()
                .filter(|(i, _)| i % k == 0 || *i + 1 == result.records.len())
                .map(|(_, r)| r.clone())
                .collect();
            trace_table(&kept)
        });
        let trace_metadata = vec![
            (CONFIG_KEY.to_string(), job.config.to_toml()),
            ("gaitsweep.job_id".to_string(), spec.id.clone()),
            ("gaitsweep.seed".to_string(), spec.seed.to_string()),
        ];
        JobOutput {
            status,
            status_stride,
            reason,
            values: {
                let v = self.values(&job, &result);
                debug_assert_eq!(v.len(), self.width, "one value per result column");
                v
            },
            trace,
            trace_metadata,
            wall_seconds: result.wall_seconds,
            work: result.records.len() as u64,
        }
    }

    fn base_description(&self) -> String {
        self.base.to_toml()
    }

    fn estimate(&self, spec: &JobSpec) -> Estimate {
        const CALIBRATION_STRIDES: usize = 300;
        let Ok(mut config) = self.config_for(spec) else {
            return Estimate { seconds: 0.0, trace_rows: 0, trace_row_bytes: 0 };
        };
        let full = Job::new(config.clone()).map(|j| j.strides).unwrap_or(0);
        let short = full.min(CALIBRATION_STRIDES);
        config.protocol.strides = Some(short.max(1));
        let seconds = match Job::new(config) {
            Ok(job) => {
                let r = job.run(spec.seed);
                r.wall_seconds * full as f64 / r.strides_walked().max(1) as f64
            }
            Err(_) => 0.0,
        };
        // ~110 columns of 8 bytes, uncompressed.
        Estimate { seconds, trace_rows: full as u64, trace_row_bytes: 900 }
    }
}
