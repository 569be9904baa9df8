//! The locomotor model as the sweep engine sees it: one job's configuration
//! from its swept values, and its summary row: the docs/model.md §8 metrics
//! per phase, after-effects, energy reduction, adaptation time constant,
//! gradient checks, pulse locking and final set-points, each column listed
//! once with how it is read.

use crate::config::{Config, ConfigError};
use crate::export::trace::{CONFIG_KEY, trace_table};
use crate::job::{Job, JobResult, Observer, Recorder};
use crate::metrics::{ExponentialFit, PhaseMetrics, PhaseStats, fit_exponential};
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
    pub const STA_TAU: &str = "sta_tau";
    pub const STA_TAU_R2: &str = "sta_tau_r2";
    pub const GRADIENT_COSINE: &str = "gradient_cosine";
    pub const PULSE_LOCKING: &str = "pulse_locking";
    pub const PULSE_LOCKED_FRACTION: &str = "pulse_locked_fraction";
}

/// The summary column of `metric` in the phase labelled `phase`.
pub fn phase_column(phase: &str, metric: &str) -> String {
    format!("{phase}.{metric}")
}

/// A split phase's exponential fits: step length and step time asymmetry.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Fits {
    pub sla: Option<ExponentialFit>,
    pub sta: Option<ExponentialFit>,
}

/// What the summary columns read: a job's result and its phases' statistics.
pub struct JobSummary<'a> {
    pub result: &'a JobResult,
    pub phases: &'a [PhaseStats],
    /// The exponential fits of step length and step time asymmetry, for
    /// split phases.
    pub fits: &'a [Fits],
}

type Read = Box<dyn Fn(&JobSummary) -> Cell + Send + Sync>;

/// One column of the summary row: its name, type, and how it is read.
struct SummaryColumn {
    name: String,
    kind: ColumnKind,
    read: Read,
}

fn column(name: String, kind: ColumnKind, read: impl Fn(&JobSummary) -> Cell + Send + Sync + 'static) -> SummaryColumn {
    SummaryColumn { name, kind, read: Box::new(read) }
}

fn float(name: String, read: impl Fn(&JobSummary) -> f64 + Send + Sync + 'static) -> SummaryColumn {
    column(name, ColumnKind::F64, move |s| Cell::F64(read(s)))
}

/// The tied phase before the first split (the baseline of after-effects).
fn baseline_index(phases: &[PhaseSpan]) -> Option<usize> {
    let first_split = phases.iter().position(|p| p.is_split())?;
    (0..first_split).rev().find(|&i| !phases[i].is_split())
}

/// Which phases a per-phase metric has a column in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phases {
    Every,
    /// Phases whose belts run at different speeds.
    Split,
    /// Tied phases right after a split (they have after-effects).
    AfterSplit,
}

impl Phases {
    /// How the guide's column dictionary names a phase of this kind.
    pub fn placeholder(self) -> &'static str {
        match self {
            Phases::Every => "<phase>",
            Phases::Split => "<split phase>",
            Phases::AfterSplit => "<tied phase after a split>",
        }
    }

    /// The phases of this kind, in protocol order.
    fn of(self, phases: &[PhaseSpan]) -> Vec<usize> {
        let after_split = |i: usize| i > 0 && !phases[i].is_split() && phases[i - 1].is_split();
        (0..phases.len())
            .filter(|&i| match self {
                Phases::Every => true,
                Phases::Split => phases[i].is_split(),
                Phases::AfterSplit => after_split(i),
            })
            .collect()
    }
}

/// Where a per-phase metric is read: its phase, and the baseline of
/// after-effects ([`baseline_index`]).
#[derive(Debug, Clone, Copy)]
struct At {
    phase: usize,
    baseline: Option<usize>,
}

type PhaseRead = fn(&JobSummary, At) -> f64;

/// A phase's window means.
fn means<'a>(s: &JobSummary<'a>, a: At) -> &'a crate::metrics::PhaseSummary {
    &s.phases[a.phase].summary
}

/// An after-effect: the early value of a tied phase after a split minus
/// the late value of the baseline (or the early value alone without a
/// baseline).
fn aftereffect(s: &JobSummary, a: At, value: fn(&crate::metrics::WindowMeans) -> f64) -> f64 {
    let e = value(&means(s, a).early);
    match a.baseline {
        Some(b) => e - value(&s.phases[b].summary.late),
        None => e,
    }
}

fn reduction(s: &JobSummary, a: At) -> f64 {
    let p = means(s, a);
    p.early.energy_rate - p.late.energy_rate
}

/// A split phase's exponential fit: of step length (`sla`) or step time asymmetry.
fn fitted(s: &JobSummary, a: At, sla: bool, value: fn(&ExponentialFit) -> f64) -> f64 {
    let f = if sla { s.fits[a.phase].sla } else { s.fits[a.phase].sta };
    f.map_or(f64::NAN, |f| value(&f))
}

/// The per-phase metrics of the summary, block by block in the summary's
/// order: a block's metrics for its first phase, then for the next. The
/// window means of every phase; the after-effects; a split phase's energy
/// reduction (absolute and relative to early) and the time constants of
/// step length and step time asymmetry with their R²; then, null unless
/// gradient checks are on / the periodic exoskeleton acts, the gradient
/// cosine, the pulse locking and the share of strides locked.
const PHASE_BLOCKS: [(Phases, &[(&str, PhaseRead)]); 6] = [
    (
        Phases::Every,
        &[
            (metric::ENERGY_EARLY, |s, a| means(s, a).early.energy_rate),
            (metric::ENERGY_LATE, |s, a| means(s, a).late.energy_rate),
            (metric::SLA_EARLY, |s, a| means(s, a).early.step_length_asymmetry),
            (metric::SLA_LATE, |s, a| means(s, a).late.step_length_asymmetry),
            (metric::STA_EARLY, |s, a| means(s, a).early.step_time_asymmetry),
            (metric::STA_LATE, |s, a| means(s, a).late.step_time_asymmetry),
        ],
    ),
    (
        Phases::AfterSplit,
        &[
            (metric::SLA_AFTEREFFECT, |s, a| aftereffect(s, a, |w| w.step_length_asymmetry)),
            (metric::STA_AFTEREFFECT, |s, a| aftereffect(s, a, |w| w.step_time_asymmetry)),
        ],
    ),
    (
        Phases::Split,
        &[
            (metric::ENERGY_REDUCTION, reduction),
            (metric::ENERGY_REDUCTION_REL, |s, a| reduction(s, a) / means(s, a).early.energy_rate),
            (metric::SLA_TAU, |s, a| fitted(s, a, true, |f| f.tau)),
            (metric::SLA_TAU_R2, |s, a| fitted(s, a, true, |f| f.r2)),
            (metric::STA_TAU, |s, a| fitted(s, a, false, |f| f.tau)),
            (metric::STA_TAU_R2, |s, a| fitted(s, a, false, |f| f.r2)),
        ],
    ),
    (Phases::Every, &[(metric::GRADIENT_COSINE, |s, a| s.phases[a.phase].gradient_cosine)]),
    (Phases::Every, &[(metric::PULSE_LOCKING, |s, a| s.phases[a.phase].pulse_locking)]),
    (Phases::Every, &[(metric::PULSE_LOCKED_FRACTION, |s, a| s.phases[a.phase].pulse_locked_fraction)]),
];

type Fixed = fn(&JobSummary) -> Cell;

/// The summary's first result columns: how the job ended.
const FIXED: [(&str, ColumnKind, Fixed); 5] = [
    ("fell", ColumnKind::Bool, |s| Cell::Bool(s.result.fell())),
    ("strides", ColumnKind::I64, |s| Cell::I64(s.result.strides_walked as i64)),
    ("strides_requested", ColumnKind::I64, |s| Cell::I64(s.result.strides_requested as i64)),
    ("fit_failures", ColumnKind::I64, |s| Cell::I64(s.result.fit_failures as i64)),
    ("first_fit_failure_stride", ColumnKind::I64, |s| {
        s.result.first_fit_failure.map_or(Cell::Null, |(stride, _)| Cell::I64(i64::from(stride)))
    }),
];

/// The summary's last result columns: the learner's final "good"
/// set-points, `p_final_1` ... `p_final_8`.
fn final_set_point(k: usize) -> String {
    format!("p_final_{}", k + 1)
}

/// Every column of the summary row, in order.
fn summary_columns(phases: &[PhaseSpan]) -> Vec<SummaryColumn> {
    let mut c: Vec<SummaryColumn> = FIXED.iter().map(|&(name, kind, read)| column(name.into(), kind, read)).collect();
    let baseline = baseline_index(phases);
    for (which, metrics) in PHASE_BLOCKS {
        for phase in which.of(phases) {
            let at = At { phase, baseline };
            for &(m, read) in metrics {
                c.push(float(phase_column(&phases[phase].label, m), move |s| read(s, at)));
            }
        }
    }
    for k in 0..8 {
        c.push(float(final_set_point(k), move |s| s.result.final_p_good.map_or(f64::NAN, |p| p[k])));
    }
    c
}

/// The model's summary columns as the guide lists them, in the order
/// [`summary_columns`] writes them, a per-phase metric once with its kind
/// of phase ([`Phases::placeholder`]): `<phase>.sla_late`.
pub fn result_columns() -> Vec<crate::export::columns::ColumnDoc> {
    use crate::export::columns::ColumnDoc;
    let mut out: Vec<ColumnDoc> = FIXED.iter().map(|(n, k, _)| ColumnDoc::new(*n, k.data_type())).collect();
    for (which, metrics) in PHASE_BLOCKS {
        for (m, _) in metrics {
            out.push(ColumnDoc::new(phase_column(which.placeholder(), m), ColumnKind::F64.data_type()));
        }
    }
    out.extend((0..8).map(|k| ColumnDoc::new(final_set_point(k), ColumnKind::F64.data_type())));
    out
}

/// Most rows a job's trace may hold (about 1 GB in memory and on disk).
pub const MAX_TRACE_ROWS: usize = 1_000_000;

/// Rows of the trace of `strides` strides keeping every `every`-th (and the last).
pub fn trace_rows(strides: usize, every: usize) -> usize {
    let every = every.max(1);
    if strides == 0 { 0 } else { strides.div_ceil(every) + usize::from(!(strides - 1).is_multiple_of(every)) }
}

/// A job's trace would be too large to keep.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "its trace would hold {rows} rows ({strides} strides, every {every}. kept), more than {MAX_TRACE_ROWS} per job; \
     raise output.trace_every or trace fewer strides"
)]
pub struct TraceTooLarge {
    pub rows: usize,
    pub strides: usize,
    pub every: usize,
}

/// Refuses a trace of more than [`MAX_TRACE_ROWS`] rows.
pub fn check_trace(strides: usize, every: usize) -> Result<(), TraceTooLarge> {
    let rows = trace_rows(strides, every);
    if rows > MAX_TRACE_ROWS { Err(TraceTooLarge { rows, strides, every }) } else { Ok(()) }
}

/// The biped, its learner and a protocol, from a resolved base configuration.
pub struct BipedModel {
    pub base: Config,
    phases: Vec<PhaseSpan>,
    columns: Vec<SummaryColumn>,
}

impl std::fmt::Debug for BipedModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BipedModel").field("base", &self.base).field("phases", &self.phases).finish()
    }
}

impl BipedModel {
    pub fn new(base: Config) -> Result<Self, ConfigError> {
        let job = Job::new(base.clone())?;
        let columns = summary_columns(&job.phases);
        Ok(BipedModel { phases: job.phases, base, columns })
    }

    /// The configuration of one job: the base with the job's assignments.
    pub fn config_for(&self, job: &JobSpec) -> Result<Config, ConfigError> {
        let mut c = self.base.clone();
        c.set_many(&job.assignments)?;
        Ok(c)
    }

    /// The summary row of a job.
    fn values(&self, result: &JobResult, phases: &[PhaseStats]) -> Vec<Cell> {
        let fits: Vec<Fits> = self
            .phases
            .iter()
            .zip(phases)
            .map(|(p, s)| {
                if p.is_split() {
                    Fits { sla: fit_exponential(&s.settled_sla), sta: fit_exponential(&s.settled_sta) }
                } else {
                    Fits::default()
                }
            })
            .collect();
        let s = JobSummary { result, phases, fits: &fits };
        self.columns.iter().map(|c| (c.read)(&s)).collect()
    }
}

impl Model for BipedModel {
    fn canonical(&self, path: &str, value: &toml::Value) -> Result<toml::Value, ModelError> {
        let mut c = self.base.clone();
        c.set(path, value.clone())?;
        // A leaf written only where it differs from its default reads back as
        // absent when set to the default: its canonical value is the one given.
        let absent = || c.optional_leaves().into_iter().find(|l| l.path == path).map(|l| l.kind.coerce(value));
        Ok(c.get(path).or_else(absent).ok_or(crate::paths::PathError::NotNumberOrBooleanSetting)?)
    }

    fn base_value(&self, path: &str) -> Option<toml::Value> {
        self.base.get(path)
    }

    fn columns(&self) -> Vec<ColumnSpec> {
        self.columns.iter().map(|c| ColumnSpec::new(c.name.clone(), c.kind)).collect()
    }

    fn run(&self, spec: &JobSpec, trace_every: Option<usize>) -> JobOutput {
        let width = self.columns.len();
        let job = match self.config_for(spec).and_then(Job::new) {
            Ok(j) => j,
            Err(e) => return JobOutput::error(e.to_string(), width),
        };
        if let Some(Err(e)) = trace_every.map(|k| check_trace(job.strides, k)) {
            return JobOutput::error(e.to_string(), width);
        }
        let mut metrics = PhaseMetrics::of(&job);
        let mut recorder = trace_every.map(Recorder::every);
        let result = match recorder.as_mut() {
            Some(r) => job.run(spec.seed, &mut [&mut metrics, r as &mut dyn Observer]),
            None => job.run(spec.seed, &mut [&mut metrics]),
        };
        let (status, status_stride, reason) = match &result.fall {
            Some(f) => (Status::Fell, Some(i64::from(f.stride)), f.fall.to_string()),
            None => (Status::Ok, None, String::new()),
        };
        let trace_metadata = vec![
            (CONFIG_KEY.to_string(), job.config.to_toml()),
            ("gaitsweep.job_id".to_string(), spec.id.clone()),
            ("gaitsweep.seed".to_string(), spec.seed.to_string()),
        ];
        JobOutput {
            status,
            status_stride,
            reason,
            values: self.values(&result, &metrics.stats()),
            trace: recorder.map(|r| trace_table(&r.into_records())),
            trace_metadata,
            wall_seconds: result.wall_seconds,
            work: result.strides_walked as u64,
        }
    }

    fn base_description(&self) -> String {
        self.base.to_toml()
    }

    fn check(&self, spec: &JobSpec, trace_every: Option<usize>) -> Result<(), ModelError> {
        // A job whose configuration does not build is an error row when it runs.
        let (Some(every), Ok(job)) = (trace_every, self.config_for(spec).and_then(Job::new)) else {
            return Ok(());
        };
        Ok(check_trace(job.strides, every)?)
    }

    fn estimate(&self, spec: &JobSpec) -> Estimate {
        // A job of up to FULL_STRIDES strides (the shipped protocols' 400 to
        // 4000, ~0.1 s) is timed whole: its phases cost differently (tied
        // baseline, split with learning, pulse quadrature), so the first 300
        // strides underestimated the pulse protocol by a quarter. A longer
        // one is timed on its first SHORT_STRIDES and scaled.
        const FULL_STRIDES: usize = 20_000;
        const SHORT_STRIDES: usize = 300;
        let Ok(mut config) = self.config_for(spec) else {
            return Estimate { seconds: 0.0, trace_rows: 0, trace_row_bytes: 0 };
        };
        // Either way with what `run` does besides walking: the phase metrics
        // and the summary's fits (timing the walk alone predicted half the
        // time of sweeps/savings.toml's jobs).
        let full = Job::new(config.clone()).map(|j| j.strides).unwrap_or(0);
        let seconds = if full <= FULL_STRIDES {
            let started = std::time::Instant::now();
            let _ = self.run(spec, None);
            started.elapsed().as_secs_f64()
        } else {
            config.protocol.strides = Some(SHORT_STRIDES);
            match Job::new(config) {
                Ok(job) => {
                    let started = std::time::Instant::now();
                    let mut metrics = PhaseMetrics::of(&job);
                    let r = job.run(spec.seed, &mut [&mut metrics]);
                    let _ = self.values(&r, &metrics.stats());
                    started.elapsed().as_secs_f64() * full as f64 / r.strides_walked.max(1) as f64
                }
                Err(_) => 0.0,
            }
        };
        // ~110 columns of 8 bytes, uncompressed.
        Estimate { seconds, trace_rows: full as u64, trace_row_bytes: 900 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trace_rows_count_every_kth_stride_and_the_last() {
        assert_eq!((trace_rows(23, 5), trace_rows(23, 11), trace_rows(23, 1), trace_rows(0, 3)), (6, 3, 23, 0));
        assert_eq!(trace_rows(20, 4), 6);
        assert!(check_trace(MAX_TRACE_ROWS, 1).is_ok());
        assert_eq!(
            check_trace(3_000_000, 2).unwrap_err().to_string(),
            "its trace would hold 1500001 rows (3000000 strides, every 2. kept), more than 1000000 per job; raise \
             output.trace_every or trace fewer strides"
        );
    }
}
