//! Running a sweep: the plan's jobs in parallel (rayon), results journaled
//! as they finish, resumable, sharded, and merged at the end.

use std::panic::AssertUnwindSafe;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{Receiver, SyncSender};
use std::time::Instant;

use crate::export::columns::ColumnDoc;

pub use super::claim::claim_folder;
use super::merge::{MergeReport, Wanted, merge};
use super::parts::{Expect, Notes, write_trace_part};
use super::plan::{Plan, PlanError, hex16, id_key};
use super::spec::{LoadedSpec, SpecError, apply_overrides};
use super::store::{Locks, Manifest, PartWriter, SkippedLine, Store, StoreError, StoredRow, git_revision};
use super::{
    Blame, Cell, ColumnKind, ColumnSpec, JobOutput, JobSpec, Located, Model, ModelError, Shard, Status, cell_of,
    kind_of,
};

/// Options of `gaitsweep run`.
#[derive(Debug, Clone)]
pub struct RunOptions {
    pub out: PathBuf,
    pub threads: usize,
    pub shard: Shard,
    pub fresh: bool,
    pub yes: bool,
    /// Stop cleanly after this many jobs (resumable), if set.
    pub max_jobs: Option<usize>,
}

/// Why a run (or a merge) stopped: one variant per cause, and the errors
/// of the spec, the plan and the folder it met.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("--threads must be at least 1")]
    ZeroThreads,
    #[error(
        "--threads {threads}: at most {max} ({MAX_THREADS_PER_CORE} per core of this machine's {cores}, and never \
         more than {MAX_THREADS})"
    )]
    TooManyThreads { threads: usize, max: usize, cores: usize },
    #[error("--max-jobs 0: must be at least 1 (leave it out to run every job)")]
    ZeroMaxJobs,
    #[error("cannot start {threads} threads: {source}")]
    Threads { threads: usize, source: rayon::ThreadPoolBuildError },
    #[error("--fresh cannot be combined with --shard (other shards may be writing)")]
    FreshWithShard,
    /// The folder holds another sweep's results (boxed: it names both).
    #[error(transparent)]
    OtherSweep(Box<DifferentSweep>),
    /// More shards than jobs: some shards would run nothing. Refused, not
    /// warned about: every shard of the split gets the same answer (the
    /// first ones would otherwise run and the rest fail or idle), and a
    /// split that cannot give each shard a job is a mistake in the command
    /// (`gaitsweep slurm` refuses it too).
    #[error(
        "--shard {shard}: the sweep has {jobs} jobs, fewer than {count} shards, so shards {first} to {count} would \
         run none; split it into at most {jobs} shards",
        count = shard.count, first = jobs + 1
    )]
    MoreShardsThanJobs { shard: Shard, jobs: usize },
    #[error(
        "{manifest}: the folder is claimed for another version of this sweep's spec than {spec} (other axes, \
         replicates or --set); every shard runs the plan the folder was claimed with. Claim it for this spec \
         first: `gaitsweep slurm` does, as does a run without --shard"
    )]
    OtherPlan { manifest: String, spec: String },
    #[error(
        "{manifest}: its columns are not those its stored spec gives ({stored} stored, {planned} planned; first \
         difference: {difference}); the manifest was edited or damaged, so nothing is merged"
    )]
    ManifestSchema { manifest: String, stored: usize, planned: usize, difference: String },
    #[error("{manifest}: {what}; the manifest was edited or damaged, so nothing is merged")]
    ManifestEdited { manifest: String, what: String },
    #[error("{dir}: no manifest.json; not a gaitsweep sweep folder")]
    NoManifest { dir: String },
    /// The model cannot be made from the manifest's stored base configuration.
    #[error("{manifest}: {source}")]
    Model { manifest: String, source: ModelError },
    #[error(transparent)]
    Spec(#[from] Located<SpecError>),
    #[error(transparent)]
    Plan(#[from] Located<PlanError>),
    #[error(transparent)]
    Store(#[from] StoreError),
}

/// A folder holding another sweep's results: both sweeps, and the settings that differ.
#[derive(Debug, thiserror::Error)]
#[error(
    "{dir}: holds results of a different sweep (`{old_name}`, identity {old_identity}; this one is `{name}`, \
     identity {identity}): {differs}. Use another --out, or --fresh to discard them"
)]
pub struct DifferentSweep {
    pub dir: String,
    pub old_name: String,
    pub old_identity: String,
    pub name: String,
    pub identity: String,
    pub differs: String,
}

impl Blame for RunError {
    fn is_input(&self) -> bool {
        match self {
            RunError::Threads { .. } => false,
            RunError::ZeroThreads
            | RunError::TooManyThreads { .. }
            | RunError::ZeroMaxJobs
            | RunError::FreshWithShard
            | RunError::OtherSweep(_)
            | RunError::OtherPlan { .. }
            | RunError::ManifestSchema { .. }
            | RunError::ManifestEdited { .. }
            | RunError::MoreShardsThanJobs { .. }
            | RunError::NoManifest { .. }
            | RunError::Model { .. } => true,
            RunError::Spec(e) => e.is_input(),
            RunError::Plan(e) => e.is_input(),
            RunError::Store(e) => e.is_input(),
        }
    }
}

/// Most worker threads per core of the machine.
pub const MAX_THREADS_PER_CORE: usize = 64;
/// Finished jobs the writer's queue holds per worker before workers wait.
pub const IN_FLIGHT_PER_THREAD: usize = 4;
/// Most worker threads on any machine.
pub const MAX_THREADS: usize = 4096;

/// The cores of this machine (1 if unknown).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Refuses 0 threads and thread counts far beyond the machine: at most
/// [`MAX_THREADS_PER_CORE`] per core, and [`MAX_THREADS`] in all.
/// Jobs a calibration times first (each with [`Model::estimate`]).
pub const CALIBRATION_JOBS: usize = 16;

/// Jobs it times in all when they fit in [`CALIBRATION_SECONDS`].
pub const CALIBRATION_JOBS_MAX: usize = 64;

/// The wall time the jobs beyond the first [`CALIBRATION_JOBS`] may take.
pub const CALIBRATION_SECONDS: f64 = 1.0;

/// The estimates of sampled jobs of `plan`, timed on `threads` workers at
/// once, as `run` would run them (so the estimate includes what the
/// threads cost each other: timed one at a time, jobs predicted a 2-thread
/// run 1.3 to 1.6 times too fast).
///
/// The jobs are a stratified sample: one from each of `k` equal stretches
/// of the plan, at a fixed pseudo-random place within it (evenly spaced
/// jobs fell in step with the plan's inner axes and timed a few learner
/// variants only; first, middle and last missed the costlier half of
/// sweeps whose last factor turns the learner on). First
/// [`CALIBRATION_JOBS`]; then, where they say that
/// [`CALIBRATION_JOBS_MAX`] would take at most [`CALIBRATION_SECONDS`]
/// more, that many (a costlier spread of jobs needs more of them).
pub fn calibrate(plan: &Plan, model: &dyn Model, threads: usize) -> Result<Calibration, RunError> {
    use rayon::prelude::*;
    let n = plan.len();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|source| RunError::Threads { threads, source })?;
    let time = |k: usize| -> Vec<super::Estimate> {
        let samples = stratified(n, k);
        pool.install(|| samples.par_iter().map(|&i| model.estimate(&plan.job(i))).collect())
    };
    let first = time(n.min(CALIBRATION_JOBS));
    let k = n.min(CALIBRATION_JOBS_MAX);
    let mean = first.iter().map(|e| e.seconds).sum::<f64>() / first.len().max(1) as f64;
    let jobs = if k > first.len() && mean * k as f64 / threads as f64 <= CALIBRATION_SECONDS { time(k) } else { first };
    // A traced job also records its strides, and its trace is encoded as
    // the run's part and, at the merge, decoded and encoded again (what
    // writing it costs besides the disk): timed once, whole.
    let mut trace_bytes = None;
    let traced_seconds = plan.first_traced().map(|job| {
        let started = Instant::now();
        let trace = model.run(&job, Some(plan.trace_every)).trace;
        // An encoding error here would be the run's too: it is reported there.
        trace_bytes = trace.as_ref().and_then(|t| crate::export::parquet_round_trip(t).ok()).map(|b| b as f64);
        started.elapsed().as_secs_f64()
    });
    Ok(Calibration { jobs, traced_seconds, trace_bytes })
}

/// What [`calibrate`] measured.
#[derive(Debug, Clone)]
pub struct Calibration {
    /// The sampled jobs' estimates.
    pub jobs: Vec<super::Estimate>,
    /// One traced job's time with its trace, if the plan traces any.
    pub traced_seconds: Option<f64>,
    /// The bytes of that job's trace as Parquet, if it has one.
    pub trace_bytes: Option<f64>,
}

impl Calibration {
    /// The mean seconds of a job.
    pub fn per_job(&self) -> f64 {
        self.jobs.iter().map(|e| e.seconds).sum::<f64>() / self.jobs.len().max(1) as f64
    }

    /// The estimated wall time of `plan` on `threads` workers.
    pub fn seconds(&self, plan: &Plan, threads: usize) -> f64 {
        let traced = plan.traced_jobs();
        let untraced = plan.len() - traced;
        let traced_each = self.traced_seconds.unwrap_or_else(|| self.per_job());
        (self.per_job() * untraced as f64 + traced_each * traced as f64) / threads as f64
    }
}

/// Bytes per value of a summary, part or timings row in the estimate of a
/// folder's size (Parquet's plain 8-byte values, and their share of the
/// definition levels and page headers)...
const BYTES_PER_VALUE: f64 = 9.0;
/// ...and per row besides (its keys' and status's share of the pages).
const BYTES_PER_ROW: f64 = 40.0;
/// Columns of the timings table.
const TIMINGS_COLUMNS: f64 = 4.0;

/// What a sweep folder will hold once every job has run and been merged,
/// in bytes: the parts (`parts/`: the rows and the trace parts) stay beside
/// the merged tables (the summary, timings and traces), so the results are
/// there twice (docs/guide/src/output.md says what may be deleted).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    pub parts: f64,
    pub merged: f64,
}

impl Footprint {
    /// Estimated from `columns` summary columns and `calibration`'s traces.
    pub fn of(plan: &Plan, columns: usize, calibration: &Calibration) -> Footprint {
        let est = &calibration.jobs;
        let rows_per_trace = est.iter().map(|e| e.trace_rows as f64).sum::<f64>() / est.len().max(1) as f64;
        // One trace as written (measured when calibrating), else the model's estimate.
        let trace = calibration.trace_bytes.unwrap_or_else(|| {
            (rows_per_trace / plan.trace_every as f64).ceil() * est.first().map_or(0.0, |e| e.trace_row_bytes as f64)
        });
        let traces = plan.traced_jobs() as f64 * trace;
        let jobs = plan.len() as f64;
        let summary = jobs * (columns as f64 * BYTES_PER_VALUE + BYTES_PER_ROW);
        // A part's rows: the summary's columns and two more.
        let parts = jobs * ((columns + 2) as f64 * BYTES_PER_VALUE + BYTES_PER_ROW);
        let timings = jobs * TIMINGS_COLUMNS * BYTES_PER_VALUE;
        Footprint { parts: parts + traces, merged: summary + timings + traces }
    }

    pub fn total(&self) -> f64 {
        self.parts + self.merged
    }
}

/// `k` job indices of `0..n`, one in each of `k` equal stretches, at a
/// place fixed by a SplitMix64 sequence (the same sample every time).
fn stratified(n: usize, k: usize) -> Vec<usize> {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    (0..k)
        .map(|i| {
            state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            let u = (z ^ (z >> 31)) as f64 / 2f64.powi(64);
            let (lo, hi) = (i * n / k, (i + 1) * n / k);
            (lo + ((hi - lo) as f64 * u) as usize).min(hi.saturating_sub(1)).max(lo)
        })
        .collect()
}

pub fn check_threads(threads: usize) -> Result<(), RunError> {
    let cores = cores();
    let max = (MAX_THREADS_PER_CORE * cores).min(MAX_THREADS);
    match threads {
        0 => Err(RunError::ZeroThreads),
        t if t > max => Err(RunError::TooManyThreads { threads: t, max, cores }),
        _ => Ok(()),
    }
}

/// What a run did.
#[derive(Debug, Clone)]
pub struct RunReport {
    pub jobs_in_plan: usize,
    pub jobs_in_shard: usize,
    pub already_done: usize,
    pub ran: usize,
    pub ok: usize,
    pub fell: usize,
    pub errors: usize,
    pub interrupted: bool,
    pub merged: Option<MergeReport>,
    /// Journal lines skipped as damaged: their jobs were not done, and ran again.
    pub skipped: Vec<SkippedLine>,
    /// Parts found empty or torn (a crash), set aside: where each was, and went; their jobs ran again.
    pub set_aside: Vec<(std::path::PathBuf, std::path::PathBuf)>,
    /// Finished jobs in the folder that this (unsharded) run's plan does
    /// not hold: they leave the summary, and their parts stay.
    pub leaving: usize,
    pub wall_seconds: f64,
    pub work: u64,
}

impl RunReport {
    /// A report before any job of this run has run.
    fn before(jobs_in_plan: usize, jobs_in_shard: usize, already_done: usize, skipped: Vec<SkippedLine>) -> Self {
        RunReport {
            jobs_in_plan,
            jobs_in_shard,
            already_done,
            ran: 0,
            ok: 0,
            fell: 0,
            errors: 0,
            interrupted: false,
            merged: None,
            skipped,
            set_aside: Vec::new(),
            leaving: 0,
            wall_seconds: 0.0,
            work: 0,
        }
    }
}

/// Where the run reports progress (the CLI draws it).
pub trait Progress: Send {
    fn start(&mut self, jobs: usize, already_done: usize);
    /// Before any job runs: `finished` jobs in the folder are not in the
    /// plan (a narrowed grid) and leave the summary; their parts stay.
    fn leaving(&mut self, _finished: usize) {}
    fn job_done(&mut self, status: Status);
    fn finish(&mut self);
}

/// Progress that reports nothing.
pub struct Silent;
impl Progress for Silent {
    fn start(&mut self, _: usize, _: usize) {}
    fn job_done(&mut self, _: Status) {}
    fn finish(&mut self) {}
}

/// The summary's first columns: the job's keys.
const KEYS: [(&str, ColumnKind); 3] =
    [("job_id", ColumnKind::Str), ("replicate", ColumnKind::I64), ("seed", ColumnKind::I64)];
/// The summary's columns after the swept ones: how the job ended.
const STATUS: [(&str, ColumnKind); 3] =
    [("status", ColumnKind::Str), ("status_stride", ColumnKind::I64), ("status_reason", ColumnKind::Str)];

/// The columns of the summary table: keys, swept paths, status, then the
/// model's results.
pub fn summary_schema(plan: &Plan, model: &dyn Model) -> Vec<ColumnSpec> {
    let mut s: Vec<ColumnSpec> = KEYS.iter().map(|(n, k)| ColumnSpec::new(*n, *k)).collect();
    for path in &plan.swept {
        let first = (!plan.is_empty()).then(|| plan.cell(0).0);
        let kind =
            first.as_ref().and_then(|a| a.iter().find(|(p, _)| p == path)).map_or(ColumnKind::F64, |(_, v)| kind_of(v));
        s.push(ColumnSpec::new(path.clone(), kind));
    }
    for (path, of) in &plan.multiple_paths {
        s.push(ColumnSpec::new(format!("{path}/{of}"), ColumnKind::F64));
    }
    if let Some(d) = &plan.design {
        s.push(ColumnSpec::new(super::design::DESIGN_ROW, ColumnKind::I64));
        for (j, path) in d.parameters().into_iter().enumerate() {
            s.push(ColumnSpec::new(path, if d.is_integer(j) { ColumnKind::I64 } else { ColumnKind::F64 }));
        }
    }
    s.extend(STATUS.iter().map(|(n, k)| ColumnSpec::new(*n, *k)));
    s.extend(model.columns());
    s
}

/// The summary's columns as the guide lists them, in the order
/// [`summary_schema`] writes them, the model's being `model`: the keys, a
/// swept path's column (of its setting's type), a `multiples_of` axis's
/// multiplier and a design's row, the status, the model's results.
pub fn summary_columns(model: Vec<ColumnDoc>) -> Vec<ColumnDoc> {
    let fixed = |list: &[(&str, ColumnKind)]| -> Vec<ColumnDoc> {
        list.iter().map(|(n, k)| ColumnDoc::new(*n, k.data_type())).collect()
    };
    let mut out = fixed(&KEYS);
    out.push(ColumnDoc::family("<swept path>", &ColumnKind::SETTINGS.map(ColumnKind::data_type)));
    out.push(ColumnDoc::new("<path>/<of>", ColumnKind::F64.data_type()));
    // With a `[design]`: its row; its parameters are swept paths too.
    out.push(ColumnDoc::new(super::design::DESIGN_ROW, ColumnKind::I64.data_type()));
    out.extend(fixed(&STATUS));
    out.extend(model);
    out
}

fn row_of(plan: &Plan, job: &JobSpec, out: &JobOutput) -> Vec<Cell> {
    let mut row = vec![Cell::Str(job.id.clone()), Cell::I64(job.replicate as i64), Cell::I64(job.seed as i64)];
    for path in &plan.swept {
        row.push(job.assignments.iter().find(|(p, _)| p == path).map_or(Cell::Null, |(_, v)| cell_of(v)));
    }
    for (path, _) in &plan.multiple_paths {
        row.push(job.multipliers.iter().find(|(p, _)| p == path).map_or(Cell::Null, |(_, m)| Cell::F64(*m)));
    }
    if let Some(d) = &plan.design {
        row.push(job.design_row.map_or(Cell::Null, |r| Cell::I64(r as i64)));
        for path in d.parameters() {
            row.push(job.assignments.iter().find(|(p, _)| *p == path).map_or(Cell::Null, |(_, v)| cell_of(v)));
        }
    }
    row.push(Cell::Str(out.status.as_str().into()));
    row.push(out.status_stride.map_or(Cell::Null, Cell::I64));
    row.push(Cell::Str(out.reason.clone()));
    row.extend(out.values.iter().cloned());
    row
}

/// The hash that says whether two runs' results belong in one table.
pub fn identity(loaded: &LoadedSpec, plan: &Plan, model: &dyn Model) -> String {
    let output = toml::to_string(&loaded.spec.output).expect("output spec serializes");
    let multiples: Vec<String> = plan.multiple_paths.iter().map(|(p, o)| format!("{p}/{o}")).collect();
    // The crate version too: a different model version's results must not mix with these.
    let mut text = format!(
        "gaitsweep sweep v1 {}\n{}\nswept={}\nmultiples={}\nseed={}\n{output}",
        env!("CARGO_PKG_VERSION"),
        model.base_description(),
        plan.swept.join(","),
        multiples.join(","),
        plan.master_seed
    );
    // A sweep without a design keeps the identity it had before designs were.
    if let Some(d) = &plan.design {
        text.push_str(&format!("\n{}", d.identity_text()));
    }
    hex16(&text)
}

/// The manifest a run writes.
pub fn manifest(loaded: &LoadedSpec, plan: &Plan, model: &dyn Model) -> Manifest {
    Manifest {
        format: super::store::FORMAT,
        name: plan.name.clone(),
        identity: identity(loaded, plan, model),
        spec: loaded.text.clone(),
        spec_path: loaded.path.display().to_string(),
        overrides: loaded.overrides.clone(),
        base_config: model.base_description(),
        jobs: plan.len(),
        schema: summary_schema(plan, model),
        version: env!("CARGO_PKG_VERSION").to_string(),
        git_revision: git_revision().to_string(),
    }
}

fn run_one(model: &dyn Model, job: &JobSpec, trace_every: usize, columns: usize) -> JobOutput {
    let every = job.traced.then_some(trace_every);
    match std::panic::catch_unwind(AssertUnwindSafe(|| model.run(job, every))) {
        Ok(out) => out,
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown".into());
            JobOutput::error(format!("internal error: {msg}"), columns)
        }
    }
}

/// What the workers send the writer: a finished job, or the error of writing its trace.
type Finished = (JobSpec, Result<JobOutput, StoreError>);

/// What the writer thread and the workers share.
struct Shared<'a> {
    plan: &'a Plan<'a>,
    model: &'a dyn Model,
    store: &'a Store,
    /// The sweep the results belong to.
    identity: &'a str,
    opts: &'a RunOptions,
    /// Set by a signal handler, or by the writer after `max_jobs`.
    stop: &'a AtomicBool,
    /// Set by the writer when it cannot record a job.
    failed: AtomicBool,
    /// Jobs the workers have started: at most `max_jobs`.
    started: AtomicUsize,
}

/// Runs (or resumes) a sweep into `opts.out`. `stop` set by a signal
/// handler stops it cleanly: jobs in flight finish and are recorded.
pub fn run(
    loaded: &LoadedSpec,
    model: &dyn Model,
    opts: &RunOptions,
    progress: &mut (dyn Progress + Send),
    stop: &AtomicBool,
) -> Result<RunReport, RunError> {
    let started = Instant::now();
    let plan = Plan::of_loaded(loaded, model, opts.yes)?;
    check_threads(opts.threads)?;
    if opts.max_jobs == Some(0) {
        return Err(RunError::ZeroMaxJobs);
    }
    if opts.shard.count > plan.len() {
        return Err(RunError::MoreShardsThanJobs { shard: opts.shard, jobs: plan.len() });
    }
    let store = Store::new(&opts.out);
    let claimed = claim_jobs(loaded, &plan, model, &store, opts)?;
    let already_done = claimed.already_done;
    let mut report = RunReport::before(plan.len(), claimed.in_shard, already_done, claimed.notes.skipped);
    report.set_aside = claimed.set_aside;
    if opts.shard == Shard::ALL {
        // Every finished job of the folder that is not one of the plan's.
        report.leaving = claimed.done.len().saturating_sub(already_done + claimed.untraced);
        if report.leaving > 0 {
            progress.leaving(report.leaving);
        }
    }
    progress.start(claimed.in_shard, already_done);
    let mut writer = PartWriter::new(&store, Store::writer_tag(opts.shard), claimed.manifest.schema.clone());
    let shared = Shared {
        plan: &plan,
        model,
        store: &store,
        identity: &claimed.manifest.identity,
        opts,
        stop,
        failed: AtomicBool::new(false),
        started: AtomicUsize::new(0),
    };
    let written = run_pending(&shared, Source::Shard(&claimed.done), &mut writer, &mut report, progress);
    let compacted = writer.compact();
    progress.finish();
    written?;
    compacted?;
    report.interrupted = report.already_done + report.ran < report.jobs_in_shard;
    if !report.interrupted && opts.shard == Shard::ALL {
        drop(claimed.done);
        report.merged = Some(merge(&store, &claimed.manifest, &Wanted::plan(&plan))?);
    }
    report.wall_seconds = started.elapsed().as_secs_f64();
    Ok(report)
}

/// Runs `jobs` (a list the caller built: a search's round) through the
/// executor of [`run`]: `opts.threads` workers, each result journaled by
/// `writer` as it finishes, rows laid out as [`summary_schema`] of `plan`
/// (its swept paths and multiples; none of its own jobs is run). Stops
/// cleanly when `stop` is set; returns the counts of what ran.
pub fn execute(
    plan: &Plan,
    model: &dyn Model,
    store: &Store,
    opts: &RunOptions,
    jobs: &[&JobSpec],
    writer: &mut PartWriter,
    stop: &AtomicBool,
) -> Result<RunReport, RunError> {
    let started = Instant::now();
    let mut report = RunReport::before(jobs.len(), jobs.len(), 0, Vec::new());
    let identity = store.sweep_identity().unwrap_or_default();
    let shared = Shared {
        plan,
        model,
        store,
        identity: &identity,
        opts,
        stop,
        failed: AtomicBool::new(false),
        started: AtomicUsize::new(0),
    };
    run_pending(&shared, Source::List(jobs), writer, &mut report, &mut Silent)?;
    report.interrupted = report.ran < jobs.len();
    report.wall_seconds = started.elapsed().as_secs_f64();
    Ok(report)
}

/// An output folder claimed for a run: its locks, the manifest written, and
/// the jobs finished in it (their ids as [`id_key`]s, sorted: the one thing
/// a run keeps per job, 8 bytes each).
struct Claimed {
    _locks: Locks,
    manifest: Manifest,
    in_shard: usize,
    already_done: usize,
    /// Jobs of the plan with a row but no trace part (which run again).
    untraced: usize,
    done: Vec<u64>,
    notes: Notes,
    set_aside: Vec<(std::path::PathBuf, std::path::PathBuf)>,
}

/// Whether job `id` is among the sorted keys `done`.
fn is_done(done: &[u64], id: &str) -> bool {
    id_key(id).is_some_and(|k| done.binary_search(&k).is_ok())
}

/// Whether `job` needs nothing more: its row is among `done` and, if it
/// is traced, its trace part is there (a trace part set aside, or lost in
/// a crash, runs its job again).
fn is_finished(store: &Store, done: &[u64], job: &JobSpec) -> bool {
    is_done(done, &job.id) && (!job.traced || store.trace_part(&job.id).symlink_metadata().is_ok_and(|m| m.is_file()))
}

/// Creates and locks the folder, claims it for this sweep and finds what is left to do.
fn claim_jobs(
    loaded: &LoadedSpec,
    plan: &Plan,
    model: &dyn Model,
    store: &Store,
    opts: &RunOptions,
) -> Result<Claimed, RunError> {
    let manifest = manifest(loaded, plan, model);
    let expect = Expect { schema: &manifest.schema, identity: &manifest.identity };
    let (locks, (done, notes), claim) =
        super::claim::claim_folder_noting(store, &manifest, opts.fresh, opts.shard, || store.read_done(expect))?;
    let (mut already_done, mut untraced) = (0, 0);
    if done.is_empty() {
        // A new folder: nothing to count.
    } else if plan.traced_jobs() == 0 {
        // Counted from the ids alone: a resumed run of millions of jobs starts in seconds.
        already_done = plan.shard_keys(opts.shard).filter(|k| done.binary_search(k).is_ok()).count();
    } else {
        // A traced job is finished only with its trace part, so its jobs are made to ask.
        for j in plan.shard(opts.shard).filter(|j| is_done(&done, &j.id)) {
            if is_finished(store, &done, &j) {
                already_done += 1;
            } else {
                untraced += 1;
            }
        }
    }
    let in_shard = plan.shard_len(opts.shard);
    Ok(Claimed { _locks: locks, manifest, in_shard, already_done, untraced, done, notes, set_aside: claim.set_aside })
}

/// The jobs the workers take: those of the run's shard of the plan that
/// are not among the sorted keys `done` (made as they are taken), or a list
/// the caller made ([`execute`]).
#[derive(Clone, Copy)]
enum Source<'a> {
    Shard(&'a [u64]),
    List(&'a [&'a JobSpec]),
}

/// Runs the jobs of `source` on a pool of `opts.threads` workers while one
/// thread records the results as they finish.
fn run_pending(
    shared: &Shared,
    source: Source,
    writer: &mut PartWriter,
    report: &mut RunReport,
    progress: &mut (dyn Progress + Send),
) -> Result<(), RunError> {
    let threads = shared.opts.threads;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|source| RunError::Threads { threads, source })?;
    // Bounded: workers wait for the writer rather than pile up finished rows.
    let (tx, rx) = std::sync::mpsc::sync_channel::<Finished>(IN_FLIGHT_PER_THREAD * threads);
    std::thread::scope(|scope| {
        let handle = scope.spawn(|| record(shared, rx, writer, report, progress));
        pool.install(|| work(shared, source, tx));
        handle.join().expect("writer thread does not panic")
    })?;
    Ok(())
}

/// The writer: journals every finished job, counts it and reports progress;
/// stops the workers after `max_jobs`, or when a job cannot be recorded.
fn record(
    shared: &Shared,
    rx: Receiver<Finished>,
    writer: &mut PartWriter,
    report: &mut RunReport,
    progress: &mut (dyn Progress + Send),
) -> Result<(), StoreError> {
    let fail = |e: StoreError| {
        shared.failed.store(true, Ordering::SeqCst);
        Err(e)
    };
    for (job, out) in rx {
        let out = match out {
            Ok(o) => o,
            Err(e) => return fail(e),
        };
        let row = StoredRow {
            id: job.id.clone(),
            row: row_of(shared.plan, &job, &out),
            wall_seconds: out.wall_seconds,
            work: out.work,
        };
        if let Err(e) = writer.push(row) {
            return fail(e);
        }
        report.ran += 1;
        report.work += out.work;
        match out.status {
            Status::Ok => report.ok += 1,
            Status::Fell => report.fell += 1,
            Status::Error => report.errors += 1,
        }
        progress.job_done(out.status);
        if shared.opts.max_jobs.is_some_and(|m| report.ran >= m) {
            shared.stop.store(true, Ordering::SeqCst);
        }
    }
    Ok(())
}

/// The workers (on the current rayon pool): take each job of `source` (of
/// a shard: those not done), run it, write its trace part, and send the
/// result to the writer; none starts once stopped, nor beyond `max_jobs`.
/// A shard's jobs are made as they are taken: what is held is the jobs in
/// flight and the writer's bounded queue.
fn work(shared: &Shared, source: Source, tx: SyncSender<Finished>) {
    use rayon::prelude::*;
    let columns = shared.model.columns().len();
    let shard = shared.opts.shard;
    let count = match source {
        Source::Shard(_) => shared.plan.shard_len(shard),
        Source::List(jobs) => jobs.len(),
    };
    (0..count).into_par_iter().for_each_with(tx, |tx, k| {
        if shared.stop.load(Ordering::SeqCst) || shared.failed.load(Ordering::SeqCst) {
            return;
        }
        let job = match source {
            Source::Shard(done) => {
                let job = shared.plan.job(shard.index - 1 + k * shard.count);
                if is_finished(shared.store, done, &job) {
                    return;
                }
                job
            }
            Source::List(jobs) => jobs[k].clone(),
        };
        if shared.opts.max_jobs.is_some_and(|m| shared.started.fetch_add(1, Ordering::SeqCst) >= m) {
            return;
        }
        let mut out = run_one(shared.model, &job, shared.plan.trace_every, columns);
        let result = match out.trace.take() {
            Some(t) => write_trace_part(shared.store, shared.identity, &job.id, &t, &out.trace_metadata).map(|_| out),
            None => Ok(out),
        };
        let _ = tx.send((job, result));
    });
}

/// Makes the model of a sweep folder from its manifest's stored base.
pub type ModelFactory<'a> = &'a dyn Fn(&Manifest) -> Result<Box<dyn Model>, ModelError>;

/// `gaitsweep merge DIR`: rebuilds the plan from the folder's manifest
/// (checking that its columns are the plan's) and compacts the parts,
/// once no other process writes into the folder. `model_for` makes the
/// model from the stored base.
pub fn merge_dir(dir: &std::path::Path, model_for: ModelFactory) -> Result<(MergeReport, Manifest), RunError> {
    let store = Store::new(dir);
    let m = store.read_manifest()?.ok_or_else(|| RunError::NoManifest { dir: dir.display().to_string() })?;
    match store.listing() {
        // `parts` a file: there is nothing to merge (a state a merge must not touch).
        Err(StoreError::WrongKind { path, folder: false }) if std::path::Path::new(&path) == store.parts() => {
            return Err(StoreError::NoParts { dir: dir.display().to_string() }.into());
        }
        other => other?,
    };
    let _lock = store.lock_exclusive()?;
    let model = model_for(&m)
        .map_err(|source| RunError::Model { manifest: store.manifest_path().display().to_string(), source })?;
    let at = |e| super::claim::at_manifest(&store, e);
    let mut spec = super::spec::parse(&m.spec, &m.spec_path).map_err(at)?;
    apply_overrides(&mut spec, &m.overrides).map_err(at)?;
    let plan = Plan::new(&spec, model.as_ref())
        .map_err(|e| super::claim::at_manifest(&store, Located::new(&m.spec_path, e)))?;
    // A `locate` folder's columns and jobs are its search's, not its grid's plan: these checks are a grid sweep's.
    if spec.locate.is_none() {
        check_schema(&store, &m, &summary_schema(&plan, model.as_ref()))?;
        check_identity(&store, &m, &spec, &plan, model.as_ref())?;
    }
    Ok((merge(&store, &m, &Wanted::plan(&plan))?, m))
}

/// Refuses a manifest whose identity is not what its own spec, overrides
/// and base configuration give with this gaitsweep (an edit, damage, or
/// another version's manifest), or whose name or version is not its spec's
/// and this gaitsweep's: the merged tables would say what did not compute
/// their rows.
fn check_identity(
    store: &Store,
    m: &Manifest,
    spec: &super::SweepSpec,
    plan: &Plan,
    model: &dyn Model,
) -> Result<(), RunError> {
    let loaded = LoadedSpec {
        spec: spec.clone(),
        path: m.spec_path.clone().into(),
        text: m.spec.clone(),
        overrides: m.overrides.clone(),
    };
    let what = if m.version != env!("CARGO_PKG_VERSION") {
        format!(
            "written by gaitsweep {} (this is {}); merge it with that version",
            m.version,
            env!("CARGO_PKG_VERSION")
        )
    } else if m.name != plan.name {
        format!("its name `{}` is not its spec's (`{}`)", m.name, plan.name)
    } else if m.base_config != model.base_description() {
        "its base configuration is not the one it resolves to".to_string()
    } else {
        let computed = identity(&loaded, plan, model);
        if computed == m.identity {
            return Ok(());
        }
        format!("its identity {} is not what its spec and base configuration give ({computed})", m.identity)
    };
    Err(RunError::ManifestEdited { manifest: store.manifest_path().display().to_string(), what })
}

/// Refuses a manifest whose column list is not what its plan gives.
fn check_schema(store: &Store, m: &Manifest, planned: &[ColumnSpec]) -> Result<(), RunError> {
    if m.schema == planned {
        return Ok(());
    }
    let describe = |c: Option<&ColumnSpec>| c.map_or("none".to_string(), |c| format!("`{}` ({:?})", c.name, c.kind));
    let k = m.schema.iter().zip(planned).take_while(|(a, b)| a == b).count();
    Err(RunError::ManifestSchema {
        manifest: store.manifest_path().display().to_string(),
        stored: m.schema.len(),
        planned: planned.len(),
        difference: format!(
            "column {} is {} stored, {} planned",
            k + 1,
            describe(m.schema.get(k)),
            describe(planned.get(k))
        ),
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_stratified_sample_has_one_job_in_each_stretch() {
        for (n, k) in [(972, 16), (972, 64), (16, 16), (5, 5), (1_000_000, 64)] {
            let s = super::stratified(n, k);
            assert_eq!(s.len(), k);
            for (i, &j) in s.iter().enumerate() {
                assert!(i * n / k <= j && j < (i + 1) * n / k, "{n} {k}: job {j} of stretch {i}");
            }
            assert_eq!(s, super::stratified(n, k), "the same sample every time");
        }
        // Not in step with an inner axis of 3 replicates x 9 conditions (27 jobs a variant).
        let s = super::stratified(972, 64);
        let offsets: std::collections::BTreeSet<usize> = s.iter().map(|j| j % 27).collect();
        assert!(offsets.len() > 20, "{offsets:?}");
    }

    use std::path::Path;

    use super::super::Toy;
    use super::super::spec::parse;
    use super::*;

    /// A fresh folder, removed with its contents when dropped (also on panic).
    fn scratch(name: &str) -> tempfile::TempDir {
        tempfile::Builder::new().prefix(&format!("gaitsweep-run-{name}-")).tempdir().unwrap()
    }

    const SPEC: &str = "name = \"t\"\nreplicates = 2\n[grid]\na = [1, 2]\n";

    fn loaded(text: &str) -> LoadedSpec {
        LoadedSpec { spec: parse(text, "t.toml").unwrap(), path: "t.toml".into(), text: text.into(), overrides: vec![] }
    }

    fn options(out: &Path, threads: usize) -> RunOptions {
        RunOptions { out: out.into(), threads, shard: Shard::ALL, fresh: false, yes: false, max_jobs: None }
    }

    fn run_toy(l: &LoadedSpec, o: &RunOptions) -> Result<RunReport, RunError> {
        run(l, &Toy, o, &mut Silent, &AtomicBool::new(false))
    }

    fn toy_model(_: &Manifest) -> Result<Box<dyn Model>, ModelError> {
        Ok(Box::new(Toy))
    }

    #[test]
    fn an_estimate_counts_traced_jobs_at_the_traced_jobs_time() {
        let est = |s: f64| super::super::Estimate { seconds: s, trace_rows: 0, trace_row_bytes: 0 };
        let c = Calibration { jobs: vec![est(1.0), est(3.0)], traced_seconds: Some(10.0), trace_bytes: None };
        assert_eq!(c.per_job(), 2.0);
        let none = loaded(SPEC);
        assert_eq!(c.seconds(&Plan::new(&none.spec, &Toy).unwrap(), 2), 2.0 * 4.0 / 2.0);
        let half = loaded(&format!("{SPEC}[output]\ntraces = \"subset\"\ntrace_replicates = [0]\n"));
        assert_eq!(c.seconds(&Plan::new(&half.spec, &Toy).unwrap(), 2), (2.0 * 2.0 + 10.0 * 2.0) / 2.0);
        let untimed = Calibration { traced_seconds: None, ..c };
        assert_eq!(untimed.seconds(&Plan::new(&half.spec, &Toy).unwrap(), 1), 8.0);
    }

    #[test]
    fn a_run_records_every_job_once_and_the_same_bytes_on_any_number_of_threads() {
        let tmp = scratch("threads");
        let d = tmp.path();
        let l = loaded(SPEC);
        let one = run_toy(&l, &options(&d.join("one"), 1)).unwrap();
        assert_eq!((one.jobs_in_plan, one.ran, one.ok, one.interrupted), (4, 4, 4, false));
        assert_eq!(one.merged.as_ref().map(|m| (m.rows, m.missing)), Some((4, 0)));
        let summary = |dir: &str| std::fs::read(d.join(dir).join("summary.parquet")).unwrap();
        for threads in [2, 3, 7] {
            let dir = format!("t{threads}");
            assert_eq!(run_toy(&l, &options(&d.join(&dir), threads)).unwrap().ran, 4);
            assert_eq!(summary("one"), summary(&dir), "{threads} threads");
        }
        // Again: nothing left to do.
        let again = run_toy(&l, &options(&d.join("one"), 2)).unwrap();
        assert!(again.skipped.is_empty());
        assert_eq!((again.already_done, again.ran), (4, 0));
        // Two shards, then a merge.
        for i in 1..=2 {
            let o = RunOptions { shard: Shard { index: i, count: 2 }, ..options(&d.join("shards"), 1) };
            let r = run_toy(&l, &o).unwrap();
            assert_eq!((r.jobs_in_shard, r.ran, r.merged.is_none()), (2, 2, true));
        }
        let (merged, _) = merge_dir(&d.join("shards"), &toy_model).unwrap();
        assert_eq!(merged.rows, 4);
        assert_eq!(summary("shards"), summary("one"));
    }

    #[test]
    fn max_jobs_runs_that_many_jobs_and_no_more_on_any_number_of_threads() {
        let tmp = scratch("max-jobs");
        let out = tmp.path().join("out");
        let l = loaded(SPEC);
        for (max, ran, done, threads) in [(1, 1, 0, 4), (2, 2, 1, 7), (5, 1, 3, 3)] {
            let o = RunOptions { max_jobs: Some(max), ..options(&out, threads) };
            let r = run_toy(&l, &o).unwrap();
            assert_eq!((r.already_done, r.ran), (done, ran), "--max-jobs {max}");
        }
        let whole = tmp.path().join("whole");
        run_toy(&l, &options(&whole, 1)).unwrap();
        let summary = |d: &Path| std::fs::read(d.join("summary.parquet")).unwrap();
        assert_eq!(summary(&out), summary(&whole));
    }

    #[test]
    fn every_run_error_says_what_to_do() {
        let tmp = scratch("errors");
        let d = tmp.path();
        let l = loaded(SPEC);
        let out = d.join("out");
        let message = |r: Result<RunReport, RunError>| {
            let e = r.unwrap_err();
            assert!(e.is_input(), "{e}");
            e.to_string()
        };
        assert_eq!(message(run_toy(&l, &options(&out, 0))), "--threads must be at least 1");
        assert_eq!(
            message(run_toy(&loaded("name = \"t\"\n[grid]\na = [-1]\n"), &options(&out, 1))),
            "t.toml: axis `a`: must be >= 0"
        );
        let empty_shards = RunOptions { shard: Shard { index: 2, count: 9 }, ..options(&out, 1) };
        assert_eq!(
            message(run_toy(&l, &empty_shards)),
            "--shard 2/9: the sweep has 4 jobs, fewer than 9 shards, so shards 5 to 9 would run none; split it into \
             at most 4 shards"
        );
        assert!(!out.exists());
        run_toy(&l, &options(&out, 1)).unwrap();
        let fresh_shard = RunOptions { fresh: true, shard: Shard { index: 1, count: 2 }, ..options(&out, 1) };
        assert_eq!(
            message(run_toy(&l, &fresh_shard)),
            "--fresh cannot be combined with --shard (other shards may be writing)"
        );
        let other = loaded("name = \"u\"\nseed = 5\n[grid]\na = [1]\n");
        let identities = [&l, &other].map(|l| identity(l, &Plan::new(&l.spec, &Toy).unwrap(), &Toy));
        assert_eq!(
            message(run_toy(&other, &options(&out, 1))),
            format!(
                "{}: holds results of a different sweep (`t`, identity {}; this one is `u`, identity {}): they \
                 differ in seed (1 there, 5 here). Use another --out, or --fresh to discard them",
                out.display(),
                identities[0],
                identities[1]
            )
        );
        let file = d.join("file");
        std::fs::write(&file, "").unwrap();
        assert_eq!(message(run_toy(&l, &options(&file, 1))), format!("{}: exists and is not a folder", file.display()));
    }

    #[test]
    fn every_merge_error_names_the_folder_or_the_spec() {
        let tmp = scratch("merge");
        let d = tmp.path();
        let empty = d.join("empty");
        std::fs::create_dir_all(&empty).unwrap();
        let e = merge_dir(&empty, &toy_model).unwrap_err();
        assert_eq!(e.to_string(), format!("{}: no manifest.json; not a gaitsweep sweep folder", empty.display()));
        let out = d.join("out");
        run_toy(&loaded(SPEC), &options(&out, 1)).unwrap();
        let store = Store::new(&out);
        let broken = |_: &Manifest| -> Result<Box<dyn Model>, ModelError> { Err("base is broken".into()) };
        let e = merge_dir(&out, &broken).unwrap_err();
        assert_eq!(e.to_string(), format!("{}: base is broken", store.manifest_path().display()));
        let good = store.read_manifest().unwrap().unwrap();
        let edit = |change: &dyn Fn(&mut Manifest)| {
            let mut m = good.clone();
            change(&mut m);
            store.write_manifest(&m).unwrap();
            merge_dir(&out, &toy_model).unwrap_err()
        };
        // Errors of the stored spec name the manifest that holds it.
        let at = store.manifest_path().display().to_string();
        let e = edit(&|m| m.overrides = vec!["replicates=0".into()]);
        assert!(matches!(e, RunError::Spec(_)), "{e:?}");
        assert_eq!(
            e.to_string(),
            format!("{at} (its stored --set replicates=0): `replicates` = 0: must be at least 1")
        );
        let e = edit(&|m| m.spec = "name = \"t\"\n[grid]\na = [-1]\n".into());
        assert!(matches!(e, RunError::Plan(_)), "{e:?}");
        assert_eq!(e.to_string(), format!("{at} (its stored t.toml): axis `a`: must be >= 0"));
        assert!(e.is_input());
        // A column list cut short: refused, naming the first column that differs.
        let e = edit(&|m| m.schema.truncate(5));
        assert_eq!(
            e.to_string(),
            format!(
                "{at}: its columns are not those its stored spec gives (5 stored, 8 planned; first difference: column \
                 6 is none stored, `status_stride` (I64) planned); the manifest was edited or damaged, so nothing is \
                 merged"
            )
        );
        let e = edit(&|m| m.schema[1].kind = super::super::ColumnKind::F64);
        assert!(
            e.to_string().contains("first difference: column 2 is `replicate` (F64) stored, `replicate` (I64) planned"),
            "{e}"
        );
        assert!(e.is_input());
        // Fields the merged tables carry that the manifest's own spec and base do not give.
        let edited = |change: &dyn Fn(&mut Manifest)| edit(change).to_string().replace(&at, "M");
        let tail = "; the manifest was edited or damaged, so nothing is merged";
        assert_eq!(
            edited(&|m| m.identity = "0".repeat(16)),
            format!(
                "M: its identity 0000000000000000 is not what its spec and base configuration give ({}){tail}",
                good.identity
            )
        );
        assert_eq!(edited(&|m| m.name = "u".into()), format!("M: its name `u` is not its spec's (`t`){tail}"));
        assert_eq!(
            edited(&|m| m.base_config = "other".into()),
            format!("M: its base configuration is not the one it resolves to{tail}")
        );
        assert_eq!(
            edited(&|m| m.version = "0.0.1".into()),
            format!(
                "M: written by gaitsweep 0.0.1 (this is {}); merge it with that version{tail}",
                env!("CARGO_PKG_VERSION")
            )
        );
        std::fs::write(store.manifest_path(), "{").unwrap();
        let e = merge_dir(&out, &toy_model).unwrap_err();
        assert!(matches!(e, RunError::Store(StoreError::BadManifest { .. })), "{e:?}");
    }

    #[test]
    fn threads_that_cannot_start_are_a_failure_not_the_users_input() {
        // The global pool can be built once: the second build fails.
        let _ = rayon::ThreadPoolBuilder::new().build_global();
        let source = rayon::ThreadPoolBuilder::new().build_global().unwrap_err();
        let e = RunError::Threads { threads: 3, source };
        assert_eq!(e.to_string(), "cannot start 3 threads: The global thread pool has already been initialized.");
        assert!(!e.is_input());
    }
}
