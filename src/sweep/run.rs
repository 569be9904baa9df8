//! Running a sweep: the plan's jobs in parallel (rayon), results journaled
//! as they finish, resumable, sharded, and merged at the end.

use std::panic::AssertUnwindSafe;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use super::plan::{Plan, hex16};
use super::spec::LoadedSpec;
use super::store::{Manifest, MergeReport, PartWriter, Store, StoreError, StoredRow, git_revision, merge};
use super::{Cell, ColumnKind, ColumnSpec, JobOutput, JobSpec, Model, Shard, Status, cell_of, kind_of};
use crate::export::write_parquet;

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

/// Errors of a run; `Input` ones exit with code 2.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{0}")]
    Input(String),
    #[error(transparent)]
    Store(#[from] StoreError),
}

impl RunError {
    pub fn is_input(&self) -> bool {
        matches!(self, RunError::Input(_) | RunError::Store(StoreError::Input(_)))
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
    pub wall_seconds: f64,
    pub work: u64,
}

/// Where the run reports progress (the CLI draws it).
pub trait Progress: Send {
    fn start(&mut self, jobs: usize, already_done: usize);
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

/// The columns of the summary table: keys, swept paths, status, then the
/// model's results.
pub fn summary_schema(plan: &Plan, model: &dyn Model) -> Vec<ColumnSpec> {
    let mut s = vec![
        ColumnSpec::new("job_id", ColumnKind::Str),
        ColumnSpec::new("replicate", ColumnKind::I64),
        ColumnSpec::new("seed", ColumnKind::I64),
    ];
    for path in &plan.swept {
        let kind = plan
            .jobs
            .first()
            .and_then(|j| j.assignments.iter().find(|(p, _)| p == path))
            .map_or(ColumnKind::F64, |(_, v)| kind_of(v));
        s.push(ColumnSpec::new(path.clone(), kind));
    }
    for (path, of) in &plan.multiple_paths {
        s.push(ColumnSpec::new(format!("{path}/{of}"), ColumnKind::F64));
    }
    s.push(ColumnSpec::new("status", ColumnKind::Str));
    s.push(ColumnSpec::new("status_stride", ColumnKind::I64));
    s.push(ColumnSpec::new("status_reason", ColumnKind::Str));
    s.extend(model.columns());
    s
}

fn row_of(plan: &Plan, job: &JobSpec, out: &JobOutput) -> Vec<Cell> {
    let mut row = vec![Cell::Str(job.id.clone()), Cell::I64(job.replicate as i64), Cell::I64(job.seed as i64)];
    for path in &plan.swept {
        row.push(job.assignments.iter().find(|(p, _)| p == path).map_or(Cell::Null, |(_, v)| cell_of(v)));
    }
    for (path, _) in &plan.multiple_paths {
        row.push(job.multipliers.iter().find(|(p, _)| p == path).map_or(Cell::Null, |(_, m)| Cell::F64(*m)));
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
    hex16(&format!(
        "gaitsweep sweep v1 {}\n{}\nswept={}\nmultiples={}\nseed={}\n{output}",
        env!("CARGO_PKG_VERSION"),
        model.base_description(),
        plan.swept.join(","),
        multiples.join(","),
        plan.master_seed
    ))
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
        jobs: plan.jobs.len(),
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
    let input = |m: String| RunError::Input(format!("{}: {m}", loaded.path.display()));
    super::plan::check_job_count(&loaded.spec, opts.yes).map_err(input)?;
    let plan = Plan::new(&loaded.spec, model).map_err(input)?;
    if opts.threads == 0 {
        return Err(RunError::Input("--threads must be at least 1".into()));
    }
    let store = Store::new(&opts.out);
    store.create()?;
    let _locks = store.lock(opts.shard)?;
    let m = manifest(loaded, &plan, model);
    claim(&store, &m, opts.fresh, opts.shard)?;
    let done: std::collections::HashSet<String> = store.read_rows(&m.schema)?.into_iter().map(|r| r.id).collect();
    let in_shard: Vec<&JobSpec> = plan.shard(opts.shard).collect();
    let pending: Vec<&JobSpec> = in_shard.iter().copied().filter(|j| !done.contains(&j.id)).collect();
    let already_done = in_shard.len() - pending.len();
    progress.start(in_shard.len(), already_done);

    let stem = format!(
        "s{}of{}-p{}-{}",
        opts.shard.index,
        opts.shard.count,
        std::process::id(),
        std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos())
    );
    let mut writer = PartWriter::new(&store, stem, m.schema.clone());
    let columns = model.columns().len();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(opts.threads)
        .build()
        .map_err(|e| RunError::Input(format!("cannot start {} threads: {e}", opts.threads)))?;
    let mut report = RunReport {
        jobs_in_plan: plan.jobs.len(),
        jobs_in_shard: in_shard.len(),
        already_done,
        ran: 0,
        ok: 0,
        fell: 0,
        errors: 0,
        interrupted: false,
        merged: None,
        wall_seconds: 0.0,
        work: 0,
    };
    let failed = AtomicBool::new(false);
    let (tx, rx) = std::sync::mpsc::channel::<(&JobSpec, Result<JobOutput, StoreError>)>();
    let write_result: Result<(), StoreError> = std::thread::scope(|scope| {
        let report = &mut report;
        let writer = &mut writer;
        let progress = &mut *progress;
        let failed = &failed;
        let plan = &plan;
        let handle = scope.spawn(move || -> Result<(), StoreError> {
            for (job, out) in rx {
                let out = match out {
                    Ok(o) => o,
                    Err(e) => {
                        failed.store(true, Ordering::SeqCst);
                        return Err(e);
                    }
                };
                let row = StoredRow {
                    id: job.id.clone(),
                    row: row_of(plan, job, &out),
                    wall_seconds: out.wall_seconds,
                    work: out.work,
                };
                if let Err(e) = writer.push(row) {
                    failed.store(true, Ordering::SeqCst);
                    return Err(e);
                }
                report.ran += 1;
                report.work += out.work;
                match out.status {
                    Status::Ok => report.ok += 1,
                    Status::Fell => report.fell += 1,
                    Status::Error => report.errors += 1,
                }
                progress.job_done(out.status);
                if opts.max_jobs.is_some_and(|m| report.ran >= m) {
                    stop.store(true, Ordering::SeqCst);
                }
            }
            Ok(())
        });
        let store = &store;
        pool.install(|| {
            use rayon::prelude::*;
            pending.par_iter().for_each_with(tx, |tx, job| {
                if stop.load(Ordering::SeqCst) || failed.load(Ordering::SeqCst) {
                    return;
                }
                let mut out = run_one(model, job, plan.trace_every, columns);
                let result = match out.trace.take() {
                    Some(t) => {
                        let p = store.trace_part(&job.id);
                        write_parquet(&p, &t, &out.trace_metadata)
                            .map(|_| out)
                            .map_err(|source| StoreError::Io { path: p.display().to_string(), source })
                    }
                    None => Ok(out),
                };
                let _ = tx.send((job, result));
            });
        });
        handle.join().expect("writer thread does not panic")
    });
    let compacted = writer.compact();
    progress.finish();
    write_result?;
    compacted?;
    report.interrupted = report.already_done + report.ran < report.jobs_in_shard;
    if !report.interrupted && opts.shard == Shard::ALL {
        let ids: Vec<String> = plan.jobs.iter().map(|j| j.id.clone()).collect();
        report.merged = Some(merge(&store, &m, &ids)?);
    }
    report.wall_seconds = started.elapsed().as_secs_f64();
    Ok(report)
}

/// Makes the model of a sweep folder from its manifest's stored base.
pub type ModelFactory<'a> = &'a dyn Fn(&Manifest) -> Result<Box<dyn Model>, String>;

/// Claims an output folder for the sweep of manifest `m` (the caller holds
/// its locks): refuses a folder holding a different sweep's results unless
/// `fresh` (which discards them; not with a shard), then writes `m`.
pub fn claim(store: &Store, m: &Manifest, fresh: bool, shard: Shard) -> Result<(), RunError> {
    if let Some(old) = store.read_manifest()? {
        if fresh {
            if shard != Shard::ALL {
                return Err(RunError::Input(
                    "--fresh cannot be combined with --shard (other shards may be writing)".into(),
                ));
            }
            store.clear()?;
        } else if old.identity != m.identity {
            return Err(RunError::Input(format!(
                "{}: holds results of a different sweep (`{}`, identity {}; this one is `{}`, identity {}): \
                 its base configuration, swept paths, seed or output options differ. Use another --out, or --fresh to discard them",
                store.dir.display(),
                old.name,
                old.identity,
                m.name,
                m.identity
            )));
        }
    }
    store.write_manifest(m)?;
    Ok(())
}

/// `gaitsweep merge DIR`: rebuilds the plan from the folder's manifest and
/// compacts the parts. `model_for` makes the model from the stored base.
pub fn merge_dir(dir: &std::path::Path, model_for: ModelFactory) -> Result<(MergeReport, Manifest), RunError> {
    let store = Store::new(dir);
    let m = store
        .read_manifest()?
        .ok_or_else(|| RunError::Input(format!("{}: no manifest.json; not a gaitsweep sweep folder", dir.display())))?;
    let _lock = store.lock_exclusive()?;
    let model = model_for(&m).map_err(RunError::Input)?;
    let mut spec = super::spec::parse(&m.spec, &m.spec_path).map_err(|e| RunError::Input(e.to_string()))?;
    for o in &m.overrides {
        super::spec::apply_override(&mut spec, o).map_err(|e| RunError::Input(format!("--set {o}: {e}")))?;
    }
    let plan = Plan::new(&spec, model.as_ref()).map_err(RunError::Input)?;
    let ids: Vec<String> = plan.jobs.iter().map(|j| j.id.clone()).collect();
    Ok((merge(&store, &m, &ids)?, m))
}
