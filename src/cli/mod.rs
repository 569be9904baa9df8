//! The command line: argument parsing and the only terminal output.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, CommandFactory, Parser, Subcommand};

use crate::config::ConfigError;

#[macro_use]
mod output;
pub mod api;
mod config_args;
mod fit;
mod locate;
mod optimum;
mod progress;
mod report;
mod simulate;
mod slurm;
mod slurm_paths;
mod status;
mod sweeps;
mod threads;
mod values;
mod verify_reference;

pub use config_args::ConfigArgs;
use optimum::OptimumArgs;
use simulate::SimulateArgs;
use values::whole_number;
pub use values::{BadSeed, NotWhole, check_path_text, seed_value, split_assignment};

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
    /// A sweep folder's progress: jobs done of the total, per shard, falls and errors, rate and time left (reads without a lock, writes nothing).
    Status {
        /// The sweep's output folder (one being written, by a Slurm array's tasks too).
        dir: PathBuf,
        /// Print it as one JSON object.
        #[arg(long)]
        json: bool,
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
        /// Draw only the panels with COLUMN = VALUE (a swept column; VALUE a number, name, boolean or a list [a, b] of any; repeatable, all must hold). Tables stay whole.
        #[arg(long = "where", value_name = "COLUMN=VALUE")]
        wheres: Vec<String>,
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
    /// Slurm account to charge (both scripts).
    #[arg(long)]
    account: Option<String>,
    /// Memory per task in sbatch's format: 500M, 4G; 0 asks for all of a node's.
    #[arg(long, value_name = "SIZE")]
    mem: Option<String>,
    /// Another sbatch option for both scripts, a long one: --sbatch --qos=long, --sbatch=--constraint=a|b (repeatable; after gaitsweep's own).
    #[arg(long = "sbatch", value_name = "OPTION", allow_hyphen_values = true)]
    sbatch: Vec<String>,
    /// The array's first task submits the merge job itself (afterok on the array; cancelled if a task fails): submit the array alone.
    #[arg(long)]
    merge_job: bool,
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
        Command::Simulate(a) => simulate::simulate(a),
        Command::VerifyReference { csv } => verify_reference::verify_reference(&csv),
        Command::Plan(a) => sweeps::plan(&a.spec.spec, &a.spec.set, a.spec.yes, a.threads, a.json),
        Command::Run(a) => sweeps::run(a),
        Command::Merge { dir } => sweeps::merge(&dir),
        Command::Status { dir, json } => status::status(&dir, json),
        Command::Locate(a) => locate::run(a),
        Command::Slurm(a) => slurm::slurm(a),
        Command::Report { dir, noise, rate, curves, wheres, lock_threshold, measures } => {
            api::report_options(noise, rate, (&curves, &wheres), lock_threshold, measures)
                .and_then(|opts| report::report(&dir, &opts))
        }
        Command::Optimum(a) => optimum::optimum(a),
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
