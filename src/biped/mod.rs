//! The locomotor model as the sweep engine sees it: one job's configuration
//! from its swept values, and its summary row: the docs/model.md §8 metrics
//! per phase, after-effects, energy reduction, adaptation time constant,
//! gradient checks, pulse locking and final set-points, each column listed
//! once with how it is read.

pub mod trace;
pub mod variants;

use crate::config::{Config, ConfigError, RECIPE_PARTS, VariantError, names_of};
use crate::job::{Job, JobResult, Observer, Recorder};
use crate::metrics::{ExponentialFit, PhaseMetrics, PhaseStats, fit_exponential};
use crate::protocol::PhaseSpan;
use crate::sweep::{Cell, ColumnKind, ColumnSpec, Difference, Estimate, JobOutput, JobSpec, Model, ModelError, Status};
use trace::{CONFIG_KEY, trace_table};
pub use variants::Variant;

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

/// The label of the first split phase: the first phase with an adaptation
/// time constant in the schema (docs/model.md §8).
pub fn split_phase(schema: &[ColumnSpec]) -> Option<String> {
    schema.iter().find_map(|c| {
        let (phase, m) = c.name.rsplit_once('.')?;
        (m == metric::SLA_TAU && phase_column(phase, m) == c.name).then(|| phase.to_string())
    })
}

/// The learning of a job whose summary has `columns`: the change of step
/// length asymmetry over the first split phase, `sla_late - sla_early`
/// (docs/model.md §14), the measure a search reads by default.
pub fn learning(columns: &[ColumnSpec]) -> Result<Difference, ModelError> {
    let none = || "the protocol has no split phase (no sla_tau column); name a summary column instead".into();
    let split = split_phase(columns).ok_or_else(none)?;
    let (minuend, subtrahend) = (phase_column(&split, metric::SLA_LATE), phase_column(&split, metric::SLA_EARLY));
    let has = |n: &str| columns.iter().any(|c| c.name == n);
    if has(&minuend) && has(&subtrahend) { Ok(Difference { minuend, subtrahend }) } else { Err(none()) }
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

/// A configuration's result columns: how each is read from its own
/// phases, and where it lies in the summary's columns.
struct Layout {
    phases: Vec<PhaseSpan>,
    columns: Vec<SummaryColumn>,
    at: Vec<usize>,
}

impl Layout {
    fn of(config: &Config) -> Result<Layout, ConfigError> {
        let phases = Job::new(config.clone())?.phases;
        let columns = summary_columns(&phases);
        Ok(Layout { phases, columns, at: Vec::new() })
    }

    fn specs(&self) -> Vec<ColumnSpec> {
        self.columns.iter().map(|c| ColumnSpec::new(c.name.clone(), c.kind)).collect()
    }
}

/// The biped, its learner and a protocol, from a resolved base
/// configuration, and the variants of it that a sweep's preset or protocol
/// axis builds jobs from ([`variants`]).
pub struct BipedModel {
    pub base: Config,
    own: Layout,
    variants: Vec<(Variant, Option<Layout>)>,
    /// The summary's result columns: the base's, and those of the variants'
    /// protocols it lacks.
    schema: Vec<ColumnSpec>,
}

impl std::fmt::Debug for BipedModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names: Vec<_> = self.variants.iter().map(|(v, _)| (&v.preset, &v.protocol)).collect();
        f.debug_struct("BipedModel").field("base", &self.base).field("variants", &names).finish()
    }
}

impl BipedModel {
    pub fn new(base: Config) -> Result<Self, ConfigError> {
        BipedModel::with_variants(base, Vec::new())
    }

    /// The model of `base` and of its `variants` (those that did not
    /// compose refuse their axis value when the sweep is planned).
    pub fn with_variants(base: Config, variants: Vec<Variant>) -> Result<Self, ConfigError> {
        let mut own = Layout::of(&base)?;
        let mut variants: Vec<(Variant, Option<Layout>)> = variants
            .into_iter()
            .map(|mut v| {
                let layout = match &v.config {
                    Ok(c) => match Layout::of(c) {
                        Ok(l) => Some(l),
                        Err(e) => {
                            v.config = Err(VariantError(e.to_string()));
                            None
                        }
                    },
                    Err(_) => None,
                };
                (v, layout)
            })
            .collect();
        let mut lists = vec![own.specs()];
        lists.extend(variants.iter().filter_map(|(_, l)| l.as_ref().map(Layout::specs)));
        let schema = variants::union(&lists);
        let place = |l: &mut Layout| {
            l.at =
                l.columns.iter().map(|c| schema.iter().position(|s| s.name == c.name).expect("in the union")).collect()
        };
        place(&mut own);
        variants.iter_mut().filter_map(|(_, l)| l.as_mut()).for_each(place);
        Ok(BipedModel { base, own, variants, schema })
    }

    /// The model a [`BipedModel::description`] describes (a sweep folder's
    /// stored `base_config`).
    pub fn from_description(text: &str) -> Result<Self, ModelError> {
        let (base, variants) = variants::read_description(text)?;
        Ok(BipedModel::with_variants(base, variants)?)
    }

    /// The base configuration and the variants, as TOML
    /// ([`variants::describe`]).
    pub fn description(&self) -> String {
        let vs: Vec<Variant> = self.variants.iter().map(|(v, _)| v.clone()).collect();
        variants::describe(&self.base, &vs)
    }

    /// The variant a job's values name (its `preset` and `protocol`
    /// values), or `None` for the base.
    fn variant_of(&self, assignments: &[(String, toml::Value)]) -> Option<&(Variant, Option<Layout>)> {
        let name = |part: &str| assignments.iter().find(|(p, _)| p == part).and_then(|(_, v)| v.as_str());
        let (preset, protocol) = (name("preset"), name("protocol"));
        if preset.is_none() && protocol.is_none() {
            return None;
        }
        self.variants.iter().find(|(v, _)| v.is_for(preset, protocol))
    }

    /// The configuration of one job: its variant's (or the base) with the
    /// job's other assignments.
    pub fn config_for(&self, job: &JobSpec) -> Result<Config, ConfigError> {
        let mut c = match self.variant_of(&job.assignments) {
            None => self.base.clone(),
            Some((v, _)) => v.config.clone().map_err(ConfigError::Variant)?,
        };
        let settings: Vec<(String, toml::Value)> =
            job.assignments.iter().filter(|(p, _)| !RECIPE_PARTS.contains(&p.as_str())).cloned().collect();
        c.set_many(&settings)?;
        Ok(c)
    }

    /// The columns of a job's own configuration.
    fn layout_for(&self, job: &JobSpec) -> &Layout {
        self.variant_of(&job.assignments).and_then(|(_, l)| l.as_ref()).unwrap_or(&self.own)
    }

    /// The summary row of a job whose configuration has `layout`'s
    /// columns: null in the others.
    fn values(&self, layout: &Layout, result: &JobResult, phases: &[PhaseStats]) -> Vec<Cell> {
        let fits: Vec<Fits> = layout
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
        let mut row = vec![Cell::Null; self.schema.len()];
        for (c, at) in layout.columns.iter().zip(&layout.at) {
            row[*at] = (c.read)(&s);
        }
        row
    }

    /// The canonical value of `part` (`preset` or `protocol`): a name the
    /// sweep's variants have, composed.
    fn canonical_part(&self, part: &'static str, value: &toml::Value) -> Result<toml::Value, ModelError> {
        let toml::Value::String(name) = value else {
            return Err(ConfigError::PartNotAName { part, value: value.to_string() }.into());
        };
        match self.variants.iter().find(|(v, _)| v.name_of(part) == Some(name.as_str())) {
            Some((v, _)) => v.config.as_ref().map(|_| value.clone()).map_err(|e| e.clone().into()),
            None if part == "preset" => Err(ConfigError::UnknownPreset(name.clone()).into()),
            None => Err(crate::protocol::ProtocolError::unknown(name, None).into()),
        }
    }
}

impl Model for BipedModel {
    fn canonical(&self, path: &str, value: &toml::Value) -> Result<toml::Value, ModelError> {
        if let Some(part) = RECIPE_PARTS.iter().find(|p| **p == path) {
            return self.canonical_part(part, value);
        }
        let mut c = self.base.clone();
        c.set(path, value.clone())?;
        if names_of(path).is_some() && value.is_str() {
            // A name stays a name: its summary column is a string column.
            return Ok(value.clone());
        }
        // A leaf written only where it differs from its default reads back as
        // absent when set to the default: its canonical value is the one given.
        let absent = || c.optional_leaves().into_iter().find(|l| l.path == path).map(|l| l.kind.coerce(value));
        Ok(c.get(path).or_else(absent).ok_or(crate::paths::PathError::NotNumberOrBooleanSetting)?)
    }

    fn base_value(&self, path: &str) -> Option<toml::Value> {
        self.base.get(path)
    }

    fn columns(&self) -> Vec<ColumnSpec> {
        self.schema.clone()
    }

    fn learning(&self, columns: &[ColumnSpec]) -> Result<Difference, ModelError> {
        learning(columns)
    }

    /// A phase's energy reduction (docs/model.md §8), the measure a search
    /// of the energy savings reads.
    fn example_measure<'c>(&self, numeric: &[&'c str]) -> Option<&'c str> {
        numeric.iter().find(|n| n.ends_with(metric::ENERGY_REDUCTION)).copied()
    }

    fn run(&self, spec: &JobSpec, trace_every: Option<usize>) -> JobOutput {
        let width = self.schema.len();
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
            values: self.values(self.layout_for(spec), &result, &metrics.stats()),
            trace: recorder.map(|r| trace_table(&r.into_records())),
            trace_metadata,
            wall_seconds: result.wall_seconds,
            work: result.strides_walked as u64,
        }
    }

    fn base_description(&self) -> String {
        self.description()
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
                    let _ = self.values(self.layout_for(spec), &r, &metrics.stats());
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
    fn the_split_phase_and_its_learning_are_found_through_the_metric_names() {
        let schema: Vec<ColumnSpec> =
            ["fell", "tied1.sla_late", "split2.sla_late", "split2.sla_tau", "split2.sla_early", "split4.sla_tau"]
                .iter()
                .map(|n| ColumnSpec::new(*n, ColumnKind::F64))
                .collect();
        assert_eq!(split_phase(&schema).as_deref(), Some("split2"));
        assert_eq!(split_phase(&schema[..3]), None);
        let d = learning(&schema).unwrap();
        assert_eq!((d.minuend.as_str(), d.subtrahend.as_str()), ("split2.sla_late", "split2.sla_early"));
        let none = "the protocol has no split phase (no sla_tau column); name a summary column instead";
        assert_eq!(learning(&schema[..3]).unwrap_err().to_string(), none);
        // A split phase without its early value has no learning either.
        assert_eq!(learning(&schema[..4]).unwrap_err().to_string(), none);
    }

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

    fn job(assignments: &[(&str, toml::Value)]) -> JobSpec {
        JobSpec {
            index: 0,
            id: "0".repeat(16),
            replicate: 0,
            seed: 1,
            assignments: assignments.iter().map(|(p, v)| (p.to_string(), v.clone())).collect(),
            multipliers: Vec::new(),
            traced: false,
            design_row: None,
        }
    }

    #[test]
    fn names_stay_names_and_a_protocol_axis_picks_its_variant_with_the_union_of_columns() {
        let short = |mut c: Config| {
            c.protocol.strides = Some(60);
            c
        };
        let base = short(Config::default());
        let mut savings = base.clone();
        savings.protocol = crate::protocol::Protocol::preset("split-savings").unwrap();
        savings.protocol.strides = Some(60);
        let variants = vec![
            Variant { preset: None, protocol: Some("classic-split".into()), config: Ok(base.clone()) },
            Variant { preset: None, protocol: Some("split-savings".into()), config: Ok(savings) },
            Variant {
                preset: None,
                protocol: Some("nope".into()),
                config: Err(VariantError("unknown protocol `nope`".into())),
            },
        ];
        let m = BipedModel::with_variants(base.clone(), variants).unwrap();
        let s = |x: &str| toml::Value::String(x.into());
        assert_eq!(m.canonical("learner.model_update", &s("rls")).unwrap(), s("rls"));
        assert_eq!(m.canonical("learner.model_update", &toml::Value::Integer(1)).unwrap(), toml::Value::Integer(1));
        assert!(m.canonical("learner.model_update", &s("lms")).unwrap_err().to_string().contains("unknown name"));
        assert_eq!(m.canonical("protocol", &s("split-savings")).unwrap(), s("split-savings"));
        assert_eq!(m.canonical("protocol", &s("nope")).unwrap_err().to_string(), "unknown protocol `nope`");
        assert!(m.canonical("protocol", &toml::Value::Integer(2)).unwrap_err().to_string().contains("must be a name"));
        let names: Vec<String> = m.columns().into_iter().map(|c| c.name).collect();
        let at = |n: &str| names.iter().position(|c| c == n).unwrap_or_else(|| panic!("no column {n}"));
        assert!(at("tied.sta_late") < at("split1.energy_early") && at("split1.sta_late") < at("split.energy_early"));
        assert!(
            at("washout.sta_late") < at("split2.energy_early") && at("split2.sta_late") < at("washout.sla_aftereffect")
        );
        let rate = ("learner.learning_rate", toml::Value::Float(2e-4));
        let job = job(&[("protocol", s("split-savings")), rate]);
        let c = m.config_for(&job).unwrap();
        assert_eq!((c.protocol.name.as_str(), c.learner.learning_rate), ("split-savings", 2e-4));
        let row = m.run(&job, None).values;
        assert_eq!(row.len(), names.len());
        assert!(matches!(row[at("split1.sla_late")], Cell::F64(_)) && row[at("split.sla_late")] == Cell::Null);
        let classic = m.run(&super::tests::job(&[("protocol", s("classic-split"))]), None).values;
        assert!(matches!(classic[at("split.sla_late")], Cell::F64(_)) && classic[at("split1.sla_late")] == Cell::Null);
        // The base alone: its own columns, as before.
        let plain = BipedModel::new(base).unwrap();
        assert_eq!(plain.columns().len(), summary_columns(&plain.own.phases).len());
        assert_eq!(plain.base_description(), plain.base.to_toml());
        let again = BipedModel::from_description(&m.base_description()).unwrap();
        assert_eq!((again.columns(), again.base_description()), (m.columns(), m.base_description()));
    }
}
