//! The command line: argument parsing and the only terminal output.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, CommandFactory, Parser, Subcommand};

use crate::config::{Config, ConfigError, Recipe};
use crate::export::write_parquet;
use crate::job::{Job, JobResult};
use crate::landscape::{LandscapeError, LandscapeRequest};
use crate::metrics::{EARLY_STRIDES, LATE_STRIDES, PhaseSummary};
use crate::optimum::{Comparison, OptimumError, OptimumRequest};

#[macro_use]
mod output;
pub mod api;
mod fit;
mod locate;
mod progress;
mod slurm;
mod sweeps;
mod threads;

#[derive(Parser)]
#[command(
    name = "gaitsweep",
    version,
    about = "Reproducible parameter sweeps of a model of human locomotor adaptation"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one job: a protocol walked and learned stride by stride.
    Simulate(SimulateArgs),
    /// Replay a golden reference case (CSV + sidecar TOML) and compare.
    VerifyReference {
        /// The case's CSV; its sidecar is the same name with .toml.
        csv: PathBuf,
    },
    /// Show a sweep's axes, job count, estimated run time and output size.
    Plan(PlanArgs),
    /// Run (or resume) a sweep in parallel; writes results/<name>/ by default.
    Run(RunArgs),
    /// Compact a sweep folder's parts into summary.parquet (and traces).
    Merge {
        /// The sweep's output folder.
        dir: PathBuf,
    },
    /// Per cell of a sweep, the level of its [locate] axis where a measure crosses a target (a search in rounds of jobs).
    Locate(LocateArgs),
    /// Write an sbatch script running a sweep as a Slurm job array of shards.
    Slurm(SlurmArgs),
    /// The set-points minimising the steady-state cost at constant belt speeds (docs/model.md §10), compared with where learning ends.
    Optimum(OptimumArgs),
    /// Calibrate free parameters so the model's mean time course matches a measured one.
    Fit(fit::FitArgs),
    /// Statistics and figures of a sweep's results, into DIR/report/.
    Report {
        /// The sweep's output folder (with summary.parquet).
        dir: PathBuf,
        /// The unresolved-noise column (default: the first swept noise.* axis that includes 0).
        #[arg(long, value_name = "COLUMN")]
        noise: Option<String>,
        /// The learning-rate column (default: learner.learning_rate).
        #[arg(long, value_name = "COLUMN")]
        rate: Option<String>,
        /// Learning curves for the traced cells with COLUMN = VALUE (repeatable; all must hold).
        #[arg(long = "curve", value_name = "COLUMN=VALUE")]
        curves: Vec<String>,
        /// Entrainment: a job locks when its pulse locking exceeds X (default: the sweep's analysis.lock_threshold).
        #[arg(long, value_name = "X")]
        lock_threshold: Option<f64>,
        /// A [design] sweep: a measure whose sensitivity indices to compute (a numeric summary column, sla or fell; repeatable; default: sla, the first after-effect, the split's energy reduction).
        #[arg(long = "measure", value_name = "COLUMN")]
        measures: Vec<String>,
    },
}

#[derive(Args)]
struct SpecArgs {
    /// The sweep spec (TOML).
    spec: PathBuf,
    /// Override the spec: replicates=2, seed=5, grid.PATH=[...], or a fixed setting PATH=VALUE (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
    /// Allow more than a million jobs.
    #[arg(long)]
    yes: bool,
}

#[derive(Args)]
struct PlanArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// Threads to estimate the run time for (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print the plan as one JSON object.
    #[arg(long)]
    json: bool,
}

#[derive(Args)]
struct RunArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// Output folder (default: results/<sweep name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Run only shard I of N (1 <= I <= N): every N-th job.
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// Discard this folder's results and start over.
    #[arg(long)]
    fresh: bool,
    /// Stop cleanly after this many jobs (the rest on the next run).
    #[arg(long, value_name = "N")]
    max_jobs: Option<usize>,
}

#[derive(Args)]
struct LocateArgs {
    /// The sweep spec (TOML) with a [locate] table.
    spec: PathBuf,
    /// Override the spec: replicates=2, locate.target=0.3, grid.PATH=[...], or a fixed setting PATH=VALUE (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    set: Vec<String>,
    /// Output folder (default: results/<sweep name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores); the answer does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Discard this folder's results and start over.
    #[arg(long)]
    fresh: bool,
}

#[derive(Args)]
struct SlurmArgs {
    #[command(flatten)]
    spec: SpecArgs,
    /// Number of shards (array tasks).
    #[arg(long)]
    shards: usize,
    /// Output folder (default: results/<sweep name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Slurm partition.
    #[arg(long)]
    partition: Option<String>,
    /// Time limit per task, e.g. 02:00:00.
    #[arg(long)]
    time: Option<String>,
    /// CPUs per task (threads of each shard).
    #[arg(long, default_value_t = 1)]
    cpus: usize,
}

/// How a job's configuration is put together: preset, then config file,
/// then protocol, then `--set`.
#[derive(Args, Clone, Default)]
pub struct ConfigArgs {
    /// Configuration TOML, on top of the preset.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
    /// Configuration preset: reference (2024 defaults) or seed2021.
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// Protocol: a built-in name (classic-split, ...) or a protocol TOML file.
    #[arg(long, value_name = "NAME|FILE")]
    pub protocol: Option<String>,
    /// Set one setting by dotted path, e.g. learner.learning_rate=5e-4 (repeatable).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
}

#[derive(Args)]
struct OptimumArgs {
    #[command(flatten)]
    config: ConfigArgs,
    /// Belt 1 speed (non-dimensional, negative).
    #[arg(long, default_value_t = -0.35, allow_hyphen_values = true)]
    belt1: f64,
    /// Belt 2 speed.
    #[arg(long, default_value_t = -0.35, allow_hyphen_values = true)]
    belt2: f64,
    /// Strides of the comparison learning run at these speeds (0: none).
    #[arg(long, default_value_t = 20000, value_parser = whole_number)]
    learn_strides: usize,
    /// Seed of the comparison learning run (0 to 2^63 - 1).
    #[arg(long, default_value_t = 1, value_parser = seed_value)]
    seed: u64,
    /// Nelder-Mead iterations at most.
    #[arg(long, default_value_t = 4000)]
    max_iters: u64,
    /// Print one JSON object.
    #[arg(long)]
    json: bool,
    /// Also walk the cost landscape through the optimum (docs/model.md §10.1) and
    /// write DIR/landscape.parquet and its two charts (SVG + PNG).
    #[arg(long, value_name = "DIR")]
    landscape: Option<std::path::PathBuf>,
    /// Landscape points on each side of the optimum, per asymmetry.
    #[arg(long, default_value_t = 10)]
    landscape_points: usize,
    /// Spacing of the landscape's asymmetry targets.
    #[arg(long, default_value_t = 0.02)]
    landscape_step: f64,
}

#[derive(Args)]
struct SimulateArgs {
    #[command(flatten)]
    config: ConfigArgs,
    /// Job seed of the noise streams (0 to 2^63 - 1, as a sweep's jobs' seeds).
    #[arg(long, default_value_t = 1, value_parser = seed_value)]
    seed: u64,
    /// Strides to walk (default: the protocol's run-length rule).
    #[arg(long, value_parser = whole_number)]
    strides: Option<usize>,
    /// Write the per-stride records as Parquet.
    #[arg(long, value_name = "OUT.parquet")]
    trace: Option<PathBuf>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    json: bool,
}

/// The command line's clap definition: what `--help` prints, for the
/// guide's command-line reference (docs/guide/src/cli.md, made from it by
/// tests/generated_docs.rs).
pub fn command() -> clap::Command {
    Cli::command()
}

/// A failure the user reads: message and exit code (2 = bad input).
#[derive(Debug)]
pub struct CliError {
    pub code: u8,
    pub message: String,
}

impl CliError {
    pub fn input(message: impl Into<String>) -> Self {
        CliError { code: 2, message: message.into() }
    }
    pub fn failure(message: impl Into<String>) -> Self {
        CliError { code: 1, message: message.into() }
    }
}

impl From<ConfigError> for CliError {
    fn from(e: ConfigError) -> Self {
        CliError::input(e.to_string())
    }
}

/// Entry point of the binary.
pub fn main() -> ExitCode {
    ExitCode::from(run_from(std::env::args_os()))
}

/// The command line run on `args` (the program's name first, as
/// `std::env::args_os` gives them): the binary's `main`, and what the
/// Python package's `gaitsweep` command runs, so that both parse, print
/// and exit alike. Returns the exit code.
pub fn run_from(args: impl IntoIterator<Item = std::ffi::OsString>) -> u8 {
    let code = match Cli::try_parse_from(args) {
        Ok(cli) => run_command(cli.command),
        Err(e) => {
            // What `Cli::parse` does, without ending the process: usage
            // errors on stderr (exit 2), help and version on stdout (0).
            let _ = e.print();
            u8::try_from(e.exit_code()).unwrap_or(2)
        }
    };
    // The Python command exits through Python: nothing of ours is left buffered.
    let _ = std::io::Write::flush(&mut std::io::stdout());
    code
}

fn run_command(command: Command) -> u8 {
    let result = threads::global_pool().and_then(|()| match command {
        Command::Simulate(a) => simulate(a),
        Command::VerifyReference { csv } => verify_reference(&csv),
        Command::Plan(a) => sweeps::plan(&a.spec.spec, &a.spec.set, a.spec.yes, a.threads, a.json),
        Command::Run(a) => sweeps::run(a),
        Command::Merge { dir } => sweeps::merge(&dir),
        Command::Locate(a) => locate::run(a),
        Command::Slurm(a) => slurm::slurm(a),
        Command::Report { dir, noise, rate, curves, lock_threshold, measures } => {
            api::report_options(noise, rate, &curves, lock_threshold, measures).and_then(|opts| report(&dir, &opts))
        }
        Command::Optimum(a) => optimum(a),
        Command::Fit(a) => fit::fit(a),
    });
    match result {
        Ok(()) => 0,
        Err(e) => {
            // Whatever of the user's input a message echoes, it reaches the terminal escaped.
            output::last_error(&crate::diagnostics::printable(&e.message));
            e.code
        }
    }
}

/// A count given on the command line as a TOML file would write it: `3950`
/// or `4e3` (a whole float below 9e15, as a dotted-path setting takes); the
/// command checks its range and names the limit.
fn whole_number(text: &str) -> Result<usize, NotWhole> {
    if let Ok(n) = text.parse::<usize>() {
        return Ok(n);
    }
    match text.parse::<f64>() {
        Ok(f) if f.fract() == 0.0 && (0.0..9.0e15).contains(&f) => Ok(f as usize),
        _ => Err(NotWhole),
    }
}

/// A seed given on the command line: 0 to 2^63 - 1, the range of a sweep
/// spec's `seed` (a TOML integer) and of the seeds a sweep's jobs get, so
/// that every seed gaitsweep takes can be written in a spec and read back
/// from a table as a signed integer.
pub fn seed_value(text: &str) -> Result<u64, BadSeed> {
    match text.trim().parse::<u64>() {
        Ok(n) if n <= i64::MAX as u64 => Ok(n),
        Ok(_) => Err(BadSeed::TooLarge),
        Err(_) => Err(BadSeed::NotANumber),
    }
}

/// A command-line seed out of range (clap prefixes the option and the value).
#[derive(Debug, thiserror::Error)]
pub enum BadSeed {
    #[error("must be at most 9223372036854775807 (2^63 - 1), as a sweep spec's `seed`")]
    TooLarge,
    #[error("a seed is a whole number from 0 to 9223372036854775807 (2^63 - 1)")]
    NotANumber,
}

/// A command-line count that is not a whole number (clap prefixes the
/// option and the value).
#[derive(Debug, thiserror::Error)]
#[error("a whole number is needed, like 3950 or 4e3")]
pub struct NotWhole;

/// Refuses a path the user gives for gaitsweep to write (a folder or file
/// name) that is not UTF-8 or holds a control character: it would become a
/// name no one can type, and the hints printed with it would be wrong.
pub fn check_path_text(what: &str, p: &Path) -> Result<(), CliError> {
    match p.to_str() {
        Some(t) if !t.contains(char::is_control) => Ok(()),
        _ => Err(CliError::input(format!(
            "{what} {:?}: a path gaitsweep writes must be UTF-8 without control characters",
            p.display().to_string()
        ))),
    }
}

/// Splits `PATH=VALUE` (`--set`) or `COLUMN=VALUE` (`--curve`).
pub fn split_assignment<'a>(option: &str, s: &'a str) -> Result<(&'a str, &'a str), CliError> {
    let form = if option == "--curve" {
        "COLUMN=VALUE, e.g. learner.learning_rate=1e-4"
    } else {
        "PATH=VALUE, e.g. learner.learning_rate=5e-4"
    };
    s.split_once('=')
        .map(|(p, v)| (p.trim(), v.trim()))
        .filter(|(p, v)| !p.is_empty() && !v.is_empty())
        .ok_or_else(|| CliError::input(format!("{option} `{s}`: expected {form}")))
}

impl From<OptimumError> for CliError {
    fn from(e: OptimumError) -> Self {
        match e {
            OptimumError::BeltSpeed { .. }
            | OptimumError::LearnStrides(_)
            | OptimumError::MaxIters(_)
            | OptimumError::Config(_) => CliError::input(e.to_string()),
            _ => CliError::failure(e.to_string()),
        }
    }
}

impl ConfigArgs {
    /// The configuration these arguments describe.
    pub fn resolve(&self) -> Result<Config, CliError> {
        let mut set = Vec::new();
        for s in &self.set {
            let (path, text) = split_assignment("--set", s)?;
            let value = crate::paths::parse_value(text).map_err(|source| ConfigError::Type {
                path: path.to_string(),
                value: text.to_string(),
                source: Box::new(source),
            })?;
            set.push((path.to_string(), value));
        }
        let recipe = Recipe {
            preset: self.preset.as_deref(),
            file: self.config.as_deref(),
            protocol: self.protocol.as_deref(),
            set: &set,
        };
        Config::compose(&recipe).map_err(|e| CliError::input(e.to_string()))
    }
}

fn simulate(a: SimulateArgs) -> Result<(), CliError> {
    let config = api::simulate_config(&a.config, a.strides)?;
    if let Some(t) = &a.trace {
        check_path_text("--trace", t)?;
        check_output_path(t, "parquet")?;
    }
    let sim = api::simulate_job(config, a.seed, a.trace.is_some())?;
    if let (Some(path), Some((table, meta))) = (&a.trace, sim.trace()) {
        write_parquet(path, &table, &meta).map_err(|e| CliError::failure(format!("{}: {e}", path.display())))?;
    }
    if a.json {
        say!("{}", sim.json());
    } else {
        print_simulate(&sim.job, &sim.result, &sim.phases, sim.seed);
    }
    Ok(())
}

/// Refuses an output path whose folder does not exist or whose extension is wrong.
pub fn check_output_path(path: &Path, ext: &str) -> Result<(), CliError> {
    if path.extension().and_then(|e| e.to_str()) != Some(ext) {
        return Err(CliError::input(format!("{}: the output file must end in .{ext}", path.display())));
    }
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(CliError::input(format!("{}: folder {} does not exist", path.display(), dir.display())));
    }
    Ok(())
}

fn fall_json(result: &JobResult) -> serde_json::Value {
    match &result.fall {
        None => serde_json::Value::Null,
        Some(f) => serde_json::json!({
            "stride": f.stride,
            "reason": f.fall.fall.kind,
            "detail": f.to_string(),
        }),
    }
}

fn simulate_json(job: &Job, result: &JobResult, phases: &[PhaseSummary], seed: u64) -> serde_json::Value {
    let finite = |x: f64| {
        if x.is_finite() { serde_json::json!(x) } else { serde_json::Value::Null }
    };
    let phase_json: Vec<_> = phases
        .iter()
        .map(|p| {
            let w = |m: &crate::metrics::WindowMeans| {
                serde_json::json!({
                    "energy_rate": finite(m.energy_rate),
                    "step_length_asymmetry": finite(m.step_length_asymmetry),
                    "step_time_asymmetry": finite(m.step_time_asymmetry),
                })
            };
            serde_json::json!({
                "label": p.label, "first_stride": p.first_stride, "last_stride": p.last_stride,
                "early": w(&p.early), "late": w(&p.late),
            })
        })
        .collect();
    serde_json::json!({
        "protocol": job.config.protocol.name,
        "seed": seed,
        "strides": result.strides_walked,
        "strides_requested": result.strides_requested,
        "fell": result.fell(),
        "fall": fall_json(result),
        "fit_failures": result.fit_failures,
        "first_fit_failure": result.first_fit_failure.map(|(s, why)| serde_json::json!({"stride": s, "reason": why.to_string()})),
        "wall_seconds": result.wall_seconds,
        "us_per_stride": finite(result.us_per_stride()),
        "phases": phase_json,
    })
}

fn print_simulate(job: &Job, result: &JobResult, phases: &[PhaseSummary], seed: u64) {
    say!(
        "{} (seed {seed}): walked {} of {} strides{}",
        job.config.protocol.name,
        result.strides_walked,
        result.strides_requested,
        match &result.fall {
            None => ", did not fall".to_string(),
            Some(f) => format!("; {f}"),
        }
    );
    say!(
        "{:<10} {:>11}  {:>17}  {:>17}  {:>17}",
        "phase",
        "strides",
        "energy rate",
        "step length asym",
        "step time asym"
    );
    say!("{:<10} {:>11}  {:>17}  {:>17}  {:>17}", "", "", "early     late", "early     late", "early     late");
    for p in phases {
        let span = if p.first_stride == 0 { "-".to_string() } else { format!("{}-{}", p.first_stride, p.last_stride) };
        say!(
            "{:<10} {:>11}  {:>8.5} {:>8.5}  {:>+8.4} {:>+8.4}  {:>+8.4} {:>+8.4}",
            p.label,
            span,
            p.early.energy_rate,
            p.late.energy_rate,
            p.early.step_length_asymmetry,
            p.late.step_length_asymmetry,
            p.early.step_time_asymmetry,
            p.late.step_time_asymmetry
        );
    }
    say!("(early: first {EARLY_STRIDES} strides after the ramp; late: last {LATE_STRIDES} strides of the phase)");
    if result.fit_failures > 0 {
        let (s, why) = result.first_fit_failure.expect("counted");
        say!("warning: the learner's fit failed in {} strides, first at stride {s}: {why}", result.fit_failures);
    }
    say!("wall time {:.4} s, {:.2} µs per stride", result.wall_seconds, result.us_per_stride());
}

fn optimum(a: OptimumArgs) -> Result<(), CliError> {
    let config = a.config.resolve()?;
    let req = OptimumRequest {
        speeds: [a.belt1, a.belt2],
        learn_strides: a.learn_strides,
        seed: a.seed,
        max_iters: a.max_iters,
    };
    let walk = LandscapeRequest { points: a.landscape_points, step: a.landscape_step, max_iters: a.max_iters };
    let (c, landscape) = api::optimum_answer(&config, &req, a.landscape.as_deref().map(|dir| (dir, &walk)))?;
    if a.json {
        say!("{}", api::optimum_value(&c, landscape.as_ref()));
    } else {
        print_optimum(&c);
        if let Some((files, l)) = &landscape {
            print_landscape(l, files);
        }
    }
    Ok(())
}

fn print_landscape(l: &crate::landscape::Landscape, files: &[std::path::PathBuf]) {
    let k = |c: Option<f64>| c.map_or("-".into(), |v| format!("{v:.4}"));
    say!("landscape: {} points; curvature d2J/da2 at the optimum:", l.points.len());
    say!("  along step length asymmetry {}, along step time asymmetry {}", k(l.curvature[0]), k(l.curvature[1]));
    for f in files {
        say!("wrote {}", f.display());
    }
}

impl From<LandscapeError> for CliError {
    fn from(e: LandscapeError) -> Self {
        match e {
            LandscapeError::Points(_) | LandscapeError::Step(_) | LandscapeError::NotAFolder(_) => {
                CliError::input(e.to_string())
            }
            LandscapeError::Optimum(o) => o.into(),
            _ => CliError::failure(e.to_string()),
        }
    }
}

fn gait_json(g: &crate::model::steady::SteadyGait, p: &crate::model::SetPoints) -> serde_json::Value {
    serde_json::json!({
        "objective": g.objective, "energy_rate": g.energy_rate,
        "step_length_asymmetry": g.step_length_asymmetry, "step_time_asymmetry": g.step_time_asymmetry,
        "theta_end": g.theta_end, "set_points": p,
    })
}

fn optimum_json(c: &Comparison) -> serde_json::Value {
    let learned = c.learned.as_ref().map(|l| {
        serde_json::json!({
            "strides": l.strides, "fell": l.fall.is_some(),
            "steady": match (&l.gait, &l.p) { (Some(g), Some(p)) => gait_json(g, p), _ => serde_json::Value::Null },
        })
    });
    serde_json::json!({
        "speeds": c.speeds,
        "start": c.start.1.as_ref().map(|g| gait_json(g, &c.start.0)),
        "optimum": gait_json(&c.optimum.gait, &c.optimum.p),
        "iterations": c.optimum.iterations,
        "learned": learned,
    })
}

fn print_optimum(c: &Comparison) {
    use crate::model::steady::SteadyGait;
    say!(
        "steady-state optimum at belt speeds {} / {} ({} Nelder-Mead iterations)",
        c.speeds[0],
        c.speeds[1],
        c.optimum.iterations
    );
    let learned_gait = c.learned.as_ref().and_then(|l| l.gait.as_ref());
    let row = |name: &str, f: &dyn Fn(&SteadyGait) -> f64| {
        let cell = |g: Option<&SteadyGait>| g.map_or("-".to_string(), |g| format!("{:>12.6}", f(g)));
        say!(
            "{name:<24} {:>12} {:>12} {:>12}",
            cell(c.start.1.as_ref()),
            cell(learned_gait),
            cell(Some(&c.optimum.gait))
        );
    };
    say!("{:<24} {:>12} {:>12} {:>12}", "", "start", "learned", "optimum");
    row("cost J", &|g| g.objective);
    row("energy rate", &|g| g.energy_rate);
    row("step length asymmetry", &|g| g.step_length_asymmetry);
    row("step time asymmetry", &|g| g.step_time_asymmetry);
    row("theta_end odd", &|g| g.theta_end[0]);
    row("theta_end even", &|g| g.theta_end[1]);
    let p_learned = c.learned.as_ref().and_then(|l| l.p);
    for k in 0..8 {
        say!(
            "{:<24} {:>12.6} {:>12} {:>12.6}",
            format!("p{}", k + 1),
            c.start.0[k],
            p_learned.map_or("-".to_string(), |p| format!("{:>12.6}", p[k])),
            c.optimum.p[k]
        );
    }
    if let Some(l) = &c.learned {
        say!("learned: the learner's set-points after {} strides at these speeds (seed {})", l.strides, l.seed);
        if let Some(f) = &l.fall {
            say!("  the learning run {f}");
        }
    }
    say!("(the set-points are redundant through the feedback: compare the gaits, not p)");
}

/// `--curve COLUMN=VALUE` conditions as numbers (booleans 1 and 0).
fn parse_curves(curves: &[String]) -> Result<Vec<(String, f64)>, CliError> {
    let mut parsed = Vec::new();
    for c in curves {
        let (col, v) = split_assignment("--curve", c)?;
        let v: f64 = match v {
            "true" => 1.0,
            "false" => 0.0,
            _ => v.parse().map_err(|_| CliError::input(format!("--curve {c}: `{v}` is not a number or boolean")))?,
        };
        parsed.push((col.to_string(), v));
    }
    Ok(parsed)
}

fn report(dir: &Path, opts: &crate::report::ReportOptions) -> Result<(), CliError> {
    let r = match api::write_report(dir, opts)? {
        api::Written::Boundary(stem) => {
            say!("wrote {}.svg and {}.png", stem.display(), stem.display());
            return Ok(());
        }
        api::Written::Sweep(r) => r,
    };
    if let Some(s) = &r.sensitivity {
        say!("{}", s.design);
        for m in &s.measures {
            say!("{}{}: {}", m.measure, m.cell, m.none.as_deref().unwrap_or(&m.counts));
            for line in &m.indices {
                say!("  {line}");
            }
        }
        for n in &r.notes {
            say!("note: {n}");
        }
        say!("wrote {} files into {}", r.files.len() + 1, dir.join("report").display());
        return Ok(());
    }
    match &r.noise_axis {
        Some(n) => say!("unresolved noise axis: {n}"),
        None => say!("no unresolved noise axis"),
    }
    let num = crate::report::format::number;
    for b in &r.breakdown {
        let group: Vec<String> = b.group.iter().map(|(k, v)| format!("{k}={}", num(*v))).collect();
        let f = |x: Option<f64>| x.map_or("beyond the tested levels".to_string(), num);
        match b.status {
            crate::report::Status::NothingToMeasure(why) => {
                say!("{:<7} {}: nothing to measure ({why})", b.measure, group.join(" "))
            }
            _ => say!(
                "{:<7} {}: learning halves at noise {} (95 % range {} .. {})",
                b.measure,
                group.join(" "),
                f(b.half),
                f(b.half_low),
                f(b.half_high)
            ),
        }
    }
    if let Some(e) = &r.entrainment {
        say!("entrainment: {}", crate::report::notes::lock_definition(e));
        for b in &e.bands {
            say!("  {}", crate::report::notes::band_words(e, b));
        }
    }
    for n in &r.notes {
        say!("note: {n}");
    }
    say!("wrote {} files into {}", r.files.len() + 1, dir.join("report").display());
    Ok(())
}

fn verify_reference(csv: &Path) -> Result<(), CliError> {
    let report = crate::reference::verify(csv)
        .map_err(|e| if e.is_input() { CliError::input(e.to_string()) } else { CliError::failure(e.to_string()) })?;
    say!("{} case {}: {} rows", report.kind, csv.display(), report.rows);
    say!("{:<22} {:>12} {:>6}  {:<22} {:>9}", "column", "max |diff|", "row", "tolerance", "of tol");
    for c in &report.columns {
        say!(
            "{:<22} {:>12.3e} {:>6}  {:<22} {:>8.1}%  {}",
            c.column,
            c.max_abs,
            c.row,
            format!("{:.0e} + {:.0e}*|ref|", c.absolute, c.relative),
            100.0 * c.worst_fraction,
            if c.passed() { "ok" } else { "FAIL" }
        );
    }
    if report.kind == "stride_map" {
        say!(
            "falls: the reference fell in {} rows; rows where only one side fell: {}",
            report.reference_falls,
            if report.fall_mismatches.is_empty() {
                "none".to_string()
            } else {
                format!("{:?}", report.fall_mismatches)
            }
        );
    }
    for n in &report.notes {
        say!("note: {n}");
    }
    if report.passed() {
        say!("PASS");
        Ok(())
    } else {
        let failed = report.columns.iter().filter(|c| !c.passed()).count();
        Err(CliError::failure(format!(
            "{}: {failed} column(s) out of tolerance, {} fall mismatch(es)",
            csv.display(),
            report.fall_mismatches.len()
        )))
    }
}
