//! `gaitsweep fit`: parses the arguments, runs `fit::fit`, prints the answer.

use std::path::PathBuf;

use clap::Args;

use super::{CliError, ConfigArgs, check_path_text, seed_value, split_assignment};
use crate::fit::{Budget, FitError, FitRequest, FitResult, check_not_set, check_out_folder, parse_free};

#[derive(Args)]
pub struct FitArgs {
    /// The measured time course (CSV): `stride` or `phase` + `stride_in_phase`, measure columns named like trace columns, optional `<column>_sd`.
    pub data: PathBuf,
    #[command(flatten)]
    pub config: ConfigArgs,
    /// A free parameter and its search bounds, e.g. learner.learning_rate=1e-5..1e-3 (repeatable; positive bounds are searched on a log scale).
    #[arg(long = "free", value_name = "PATH=LO..HI")]
    pub free: Vec<String>,
    /// Replicates of the model per evaluation (their mean is fitted; the same seeds at every evaluation).
    #[arg(long, default_value_t = 8)]
    pub replicates: u32,
    /// Master seed of the replicates' seeds (as a sweep's `seed`: 0 to 2^63 - 1).
    #[arg(long, default_value_t = 1, value_parser = seed_value)]
    pub seed: u64,
    /// Points of the coarse start (a grid for one free parameter, a Latin hypercube for more).
    #[arg(long, default_value_t = Budget::default().start_points)]
    pub start_points: usize,
    /// Nelder-Mead iterations of each local search at most.
    #[arg(long, default_value_t = Budget::default().iterations)]
    pub max_iters: u64,
    /// Write fit.json, fit.parquet (the fitted mean trace) and fit.svg / fit.png into DIR.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the answer as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Most points of the coarse start.
const MAX_START_POINTS: usize = 10_000;

pub fn fit(a: FitArgs) -> Result<(), CliError> {
    let (r, files) = fitted(&a).map_err(CliError::from)?;
    if a.json {
        say!("{}", crate::fit::output::fit_json(&r));
    } else {
        print_fit(&r);
        for f in &files {
            say!("wrote {}", f.display());
        }
    }
    if let Some(w) = infinite_starts_warning(&r, a.start_points) {
        tell!("warning: {w}");
    }
    Ok(())
}

/// Why `fit` failed: the command's error (the user's input, or the files
/// of `--out` not written), or the fit itself (an input error, or a search
/// that found no finite objective, which is the model's failure, not the
/// disk's: the Python package tells them apart).
#[derive(Debug)]
pub enum FittedError {
    Cli(CliError),
    Fit(FitError),
}

impl From<CliError> for FittedError {
    fn from(e: CliError) -> Self {
        FittedError::Cli(e)
    }
}

impl From<FittedError> for CliError {
    fn from(e: FittedError) -> Self {
        match e {
            FittedError::Cli(e) => e,
            FittedError::Fit(e) => fit_error(e),
        }
    }
}

/// `fit`'s work without the terminal: the fit, and the files written into
/// `--out` (none without it).
pub fn fitted(a: &FitArgs) -> Result<(FitResult, Vec<PathBuf>), FittedError> {
    let config = a.config.resolve()?;
    let free = a.free.iter().map(|s| parse_free(s)).collect::<Result<Vec<_>, _>>();
    let free = free.map_err(|e| CliError::input(e.to_string()))?;
    let set = a.config.set.iter().map(|s| split_assignment("--set", s).map(|(p, v)| (p.into(), v.into())));
    check_not_set(&free, &set.collect::<Result<Vec<_>, _>>()?).map_err(fit_error)?;
    if let Some(dir) = &a.out {
        check_path_text("--out", dir)?;
        check_out_folder(dir).map_err(fit_error)?;
    }
    if !(1..=MAX_START_POINTS).contains(&a.start_points) {
        return Err(FittedError::Cli(CliError::input(format!(
            "--start-points {}: must be at least 1 and at most {MAX_START_POINTS}",
            a.start_points
        ))));
    }
    let budget = Budget { start_points: a.start_points, iterations: a.max_iters, ..Budget::default() };
    let req = FitRequest { config, data: a.data.clone(), free, replicates: a.replicates, seed: a.seed, budget };
    let r = crate::fit::fit(&req).map_err(FittedError::Fit)?;
    let files = match &a.out {
        Some(dir) => crate::fit::output::write(dir, &r).map_err(|e| CliError::failure(e.to_string()))?,
        None => Vec::new(),
    };
    Ok((r, files))
}

/// What the user is told of start points without a finite objective, if
/// any (`start_points` of them in all).
pub fn infinite_starts_warning(r: &FitResult, start_points: usize) -> Option<String> {
    let (at, why) = r.first_infinite.as_ref()?;
    Some(format!(
        "{} of {start_points} start points have no finite objective (at the first, {at}: {why}); the fit is the best \
         of the others",
        r.infinite_starts
    ))
}

/// Exit 2 for what the user gave, 1 for a fit that failed.
fn fit_error(e: FitError) -> CliError {
    if e.is_input() { CliError::input(e.to_string()) } else { CliError::failure(e.to_string()) }
}

fn print_fit(r: &FitResult) {
    let num = crate::report::format::number;
    say!("fit to {} ({} values, {} replicates, seed {})", r.data.file.display(), r.values, r.replicates, r.seed);
    for p in &r.parameters {
        let side = |v: f64, at: bool| if at { format!("{} (the bound)", num(v)) } else { num(v) };
        say!(
            "  {} = {}  (95 % range {} .. {})",
            p.free.path,
            num(p.value),
            side(p.low, p.low_at_bound),
            side(p.high, p.high_at_bound)
        );
    }
    say!(
        "objective {} (best start {}), profile threshold +{}",
        num(r.objective),
        num(r.start_objective),
        num(r.threshold)
    );
    for (m, rms) in &r.residual_rms {
        say!("  residual RMS {m}: {}", num(*rms));
    }
    say!("{} evaluations, {} jobs", r.evaluations, r.jobs);
}
