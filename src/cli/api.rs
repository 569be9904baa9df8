//! The commands' work without the terminal, for the Python package
//! (`python/`). Each function here is what its command runs before it
//! prints (the command calls it), so that a notebook gets the command
//! line's results and bytes, its error messages, and its rule for whose an
//! error is ([`CliError::code`]: 2 for the user's input). Nothing here
//! prints, and nothing installs a signal handler: the caller brings its own
//! stop flag and progress.

use std::path::{Path, PathBuf};

use super::{CliError, ConfigArgs};
use crate::biped::trace::{CONFIG_KEY, trace_table};
use crate::biped::{BipedModel, MAX_TRACE_ROWS};
use crate::config::Config;
use crate::export::Table;
use crate::job::{Job, JobResult, Observer, Recorder, StrideRecord};
use crate::landscape::{Landscape, LandscapeError, LandscapeRequest};
use crate::metrics::{PhaseMetrics, PhaseSummary};
use crate::optimum::{Comparison, OptimumRequest};
use crate::protocol::MAX_STRIDES;
use crate::report::{Report, ReportOptions};
use crate::search::LocateOptions;
use crate::sweep::run::{RunOptions, cores, summary_schema};
use crate::sweep::{LoadedSpec, Plan, Shard, rows_to_table};

pub use super::fit::{FitArgs, FittedError, fitted, infinite_starts_warning};
pub use super::sweeps::skipped_warning;
pub use super::threads::global_pool;

/// Where a sweep spec comes from.
#[derive(Debug, Clone)]
pub enum SpecSource {
    /// A spec file: the command line's SPEC.
    File(PathBuf),
    /// Spec text and the path it stands for (see [`LoadedSpec::from_text`]).
    Text { text: String, path: PathBuf },
}

impl SpecSource {
    /// The spec read with the `--set` overrides `set`, and the model of its
    /// base configuration: how `plan`, `run` and `locate` load SPEC.
    pub fn load(&self, set: &[String]) -> Result<(LoadedSpec, BipedModel), CliError> {
        let loaded = match self {
            SpecSource::File(path) => LoadedSpec::load(path, set)?,
            SpecSource::Text { text, path } => LoadedSpec::from_text(text.clone(), path, set)?,
        };
        // A preset or protocol axis builds its jobs from their variants of the base.
        let variants = super::sweeps::variants(&loaded)?;
        let model = BipedModel::with_variants(super::sweeps::base_config(&loaded)?, variants)?;
        Ok((loaded, model))
    }
}

/// `plan --json`'s object for `spec` with `set`, estimated for `threads`.
pub fn plan_json(
    spec: &SpecSource,
    set: &[String],
    yes: bool,
    threads: Option<usize>,
) -> Result<serde_json::Value, CliError> {
    let (loaded, model) = spec.load(set)?;
    Ok(super::sweeps::planned(&loaded, &model, yes, threads)?.json())
}

/// What `gaitsweep run` is given: SPEC and its flags.
#[derive(Debug, Clone)]
pub struct RunRequest {
    pub spec: SpecSource,
    pub set: Vec<String>,
    pub yes: bool,
    pub out: Option<PathBuf>,
    pub threads: Option<usize>,
    /// `I/N`.
    pub shard: Option<String>,
    pub fresh: bool,
    pub max_jobs: Option<usize>,
}

/// A sweep ready for the engine (`sweep::run::run`): the spec, its model
/// and the run's options.
pub struct RunSetup {
    pub loaded: LoadedSpec,
    pub model: BipedModel,
    pub opts: RunOptions,
}

impl RunRequest {
    /// Checks the flags and reads the spec, in the order `run` does.
    pub fn setup(self) -> Result<RunSetup, CliError> {
        let shard: Shard = match &self.shard {
            Some(s) => s.parse::<Shard>()?,
            None => Shard::ALL,
        };
        if let Some(out) = &self.out {
            super::check_path_text("--out", out)?;
        }
        let (loaded, model) = self.spec.load(&self.set)?;
        let opts = RunOptions {
            out: super::sweeps::out_dir(&loaded, self.out),
            threads: self.threads.unwrap_or_else(cores),
            shard,
            fresh: self.fresh,
            yes: self.yes,
            max_jobs: self.max_jobs,
        };
        Ok(RunSetup { loaded, model, opts })
    }
}

impl RunSetup {
    /// The summary's columns without rows: what a run that merged nothing
    /// (one shard of several, or stopped by `max_jobs`) has to show.
    pub fn empty_summary(&self) -> Result<Table, CliError> {
        let plan = Plan::of_loaded(&self.loaded, &self.model, self.opts.yes)?;
        Ok(rows_to_table(&summary_schema(&plan, &self.model), &[]))
    }
}

/// What `gaitsweep locate` is given: SPEC and its flags.
#[derive(Debug, Clone)]
pub struct LocateRequest {
    pub spec: SpecSource,
    pub set: Vec<String>,
    pub out: Option<PathBuf>,
    pub threads: Option<usize>,
    pub fresh: bool,
}

/// A search ready for `search::locate`.
pub struct LocateSetup {
    pub loaded: LoadedSpec,
    pub model: BipedModel,
    pub opts: LocateOptions,
}

impl LocateRequest {
    /// Checks the flags and reads the spec, in the order `locate` does.
    pub fn setup(self) -> Result<LocateSetup, CliError> {
        if let Some(out) = &self.out {
            super::check_path_text("--out", out)?;
        }
        let (loaded, model) = self.spec.load(&self.set)?;
        let opts = LocateOptions {
            out: super::sweeps::out_dir(&loaded, self.out),
            threads: self.threads.unwrap_or_else(cores),
            fresh: self.fresh,
        };
        Ok(LocateSetup { loaded, model, opts })
    }
}

/// One job walked as `simulate` walks it: its summary, and every stride's
/// record when a trace is asked for.
pub struct Simulation {
    pub job: Job,
    pub result: JobResult,
    pub phases: Vec<PhaseSummary>,
    pub seed: u64,
    pub records: Option<Vec<StrideRecord>>,
}

/// `simulate`'s configuration: the arguments resolved, `--strides` applied.
pub fn simulate_config(config: &ConfigArgs, strides: Option<usize>) -> Result<Config, CliError> {
    let mut config = config.resolve()?;
    if let Some(n) = strides {
        if !(1..=MAX_STRIDES).contains(&n) {
            return Err(CliError::input(format!("--strides must be at least 1 and at most {MAX_STRIDES} (got {n})")));
        }
        config.protocol.strides = Some(n);
    }
    Ok(config)
}

/// Walks the job of `config` with job seed `seed`, keeping every stride's
/// record if `trace` (refused first when the trace would exceed
/// [`MAX_TRACE_ROWS`] rows).
pub fn simulate_job(config: Config, seed: u64, trace: bool) -> Result<Simulation, CliError> {
    let job = Job::new(config)?;
    if trace && job.strides > MAX_TRACE_ROWS {
        return Err(CliError::input(format!(
            "--trace of {} strides: a trace holds at most {MAX_TRACE_ROWS} rows (~1 GB); walk fewer strides",
            job.strides
        )));
    }
    let mut metrics = PhaseMetrics::of(&job);
    let mut recorder = trace.then(|| Recorder::every(1));
    let result = match recorder.as_mut() {
        Some(r) => job.run(seed, &mut [&mut metrics, r as &mut dyn Observer]),
        None => job.run(seed, &mut [&mut metrics]),
    };
    let phases = metrics.summaries();
    let records = recorder.map(Recorder::into_records);
    Ok(Simulation { job, result, phases, seed, records })
}

impl Simulation {
    /// `simulate --json`'s object.
    pub fn json(&self) -> serde_json::Value {
        super::simulate::simulate_json(&self.job, &self.result, &self.phases, self.seed)
    }

    /// The trace table and its metadata as `--trace` writes them (none
    /// without a trace).
    pub fn trace(&self) -> Option<(Table, Vec<(String, String)>)> {
        let records = self.records.as_ref()?;
        let meta = vec![
            (CONFIG_KEY.to_string(), self.job.config.to_toml()),
            ("gaitsweep.seed".to_string(), self.seed.to_string()),
            ("gaitsweep.version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
            crate::platform::Platform::current().metadata(),
        ];
        Some((trace_table(records), meta))
    }
}

/// The landscape through the optimum and the files it was written to.
pub type LandscapeFiles = (Vec<PathBuf>, Landscape);

/// `optimum`'s answer: the comparison, and the landscape through the
/// optimum written into the folder `landscape` names, if it does (its
/// request checked before anything runs).
pub fn optimum_answer(
    config: &Config,
    req: &OptimumRequest,
    landscape: Option<(&Path, &LandscapeRequest)>,
) -> Result<(Comparison, Option<LandscapeFiles>), LandscapeError> {
    if let Some((dir, walk)) = landscape {
        walk.validate_for(dir)?;
    }
    let c = crate::optimum::compare(config, req)?;
    let landscape = match landscape {
        Some((dir, walk)) => {
            let l = crate::landscape::through(config, &c, walk)?;
            Some((l.write(dir)?, l))
        }
        None => None,
    };
    Ok((c, landscape))
}

/// `optimum --json`'s object.
pub fn optimum_value(c: &Comparison, landscape: Option<&LandscapeFiles>) -> serde_json::Value {
    /// The landscape's part of `optimum --json` (keys in order of name, as serde_json writes them).
    #[derive(serde::Serialize)]
    struct LandscapeJson<'a> {
        curvature_step_length: Option<f64>,
        curvature_step_time: Option<f64>,
        points: usize,
        files: &'a [PathBuf],
    }
    let mut v = super::optimum::optimum_json(c);
    if let Some((files, l)) = landscape {
        let part = LandscapeJson {
            curvature_step_length: l.curvature[0],
            curvature_step_time: l.curvature[1],
            points: l.points.len(),
            files,
        };
        v["landscape"] = serde_json::to_value(part).expect("plain data serializes");
    }
    v
}

/// `report`'s options from its flags (`--curve COLUMN=VALUE` read as the
/// command reads it; `measures`: a design's `--measure`s, empty for the
/// default set).
pub fn report_options(
    noise: Option<String>,
    rate: Option<String>,
    (curves, wheres): (&[String], &[String]),
    lock_threshold: Option<f64>,
    measures: Vec<String>,
) -> Result<ReportOptions, CliError> {
    let curves = super::report::parse_curves(curves)?;
    let wheres = super::report::parse_wheres(wheres)?;
    Ok(ReportOptions { noise, rate, curves, wheres, lock_threshold, measures })
}

/// What `report` wrote into `DIR/report/`.
pub enum Written {
    /// A search's folder (with `thresholds.parquet`): the boundary figure's
    /// stem (`.svg` and `.png`).
    Boundary(PathBuf),
    /// A sweep's statistics and figures (boxed: a report is large beside a path).
    Sweep(Box<Report>),
}

/// `report DIR`: the boundary of a search's folder, or the report of a sweep's.
pub fn write_report(dir: &Path, opts: &ReportOptions) -> Result<Written, CliError> {
    if dir.join("thresholds.parquet").exists() {
        if !opts.wheres.is_empty() {
            return Err(CliError::input(format!(
                "--where: {} holds a search (thresholds.parquet), whose report is the one boundary figure of every \
                 combination; --where chooses the panels of a grid sweep's report",
                dir.display()
            )));
        }
        return Ok(Written::Boundary(crate::search::figure::boundary(dir)?));
    }
    crate::report::report(dir, opts)
        .map(|r| Written::Sweep(Box::new(r)))
        .map_err(|e| if e.is_input() { CliError::input(e.to_string()) } else { CliError::failure(e.to_string()) })
}
