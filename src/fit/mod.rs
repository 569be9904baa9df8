//! Fitting the model to a measured time course (`gaitsweep fit`): free
//! configuration paths are calibrated so that the mean of R replicates of
//! the model (docs/model.md §5 with the noise of §6) matches the gait
//! metrics of docs/model.md §8 a user measured, stride by stride.
//!
//! * `data`: DATA.csv read, checked and placed on the protocol's strides;
//! * `objective`: the weighted sum of squares against the mean of R
//!   replicates under common random numbers (deterministic);
//! * `search`: a coarse parallel start over the bounds (log scale for
//!   positive parameters), then Nelder–Mead from its best points;
//! * `ci`: the 95 % range of each parameter from the objective's profile;
//! * `output`: fit.json, the fitted mean trace (fit.parquet) and a figure of
//!   data and fit.

pub mod ci;
pub mod data;
pub mod objective;
pub mod output;
pub mod search;

use std::path::PathBuf;

pub use data::{Data, DataError};
pub use objective::{Free, Infinite, Objective};
pub use search::Budget;

use crate::config::{Config, ConfigError};
use crate::job::Job;

/// Most replicates per evaluation.
pub const MAX_REPLICATES: u32 = 1000;

/// Why a fit cannot start; `Display` is what the user reads.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    #[error(transparent)]
    Data(#[from] DataError),
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error("no free parameter: give at least one --free PATH=LO..HI, e.g. learner.learning_rate=1e-5..1e-3")]
    NoFree,
    #[error("--free `{0}`: expected PATH=LO..HI, e.g. learner.learning_rate=1e-5..1e-3")]
    FreeSyntax(String),
    #[error("--free {path}: `{text}` is not a number")]
    FreeNumber { path: String, text: String },
    #[error("--free {path}={low}..{high}: the lower bound must be below the upper one")]
    FreeOrder { path: String, low: f64, high: f64 },
    #[error("--free {path}: unknown setting{hint}")]
    FreeUnknown { path: String, hint: String },
    #[error("--free {path}: the setting is {kind}, not a real number; only real-valued settings can be fitted")]
    FreeNotReal { path: String, kind: &'static str },
    #[error("--free {path} is given twice")]
    FreeTwice { path: String },
    #[error("--free {path}: the bound {value} is not a valid value: {source}")]
    FreeBound { path: String, value: f64, source: Box<ConfigError> },
    #[error("--replicates {0}: must be at least 1 and at most {MAX_REPLICATES}")]
    Replicates(u32),
    #[error("{}: {values} values for {free} free parameters: a fit needs more values than parameters", file.display())]
    TooFewValues { file: PathBuf, values: usize, free: usize },
    #[error(
        "--free {path} is also fixed by --set {path}={value}: a fitted setting takes its values from the search; \
         remove one of them"
    )]
    FreeAlsoSet { path: String, value: String },
    #[error(
        "--out {}: exists and is not a folder; fit.json, fit.parquet and the figures go into a folder",
        .0.display()
    )]
    OutNotAFolder(PathBuf),
    /// The search found no point with a finite objective: there is no fit.
    #[error(
        "no fit: the objective is infinite at every point searched ({points} start points and the local searches \
         from the best of them); at the first start point, {at}: {why}. Narrow or move the --free bounds, or change \
         the configuration, so that the model walks the data's strides"
    )]
    NoFiniteObjective { points: usize, at: String, why: Infinite },
}

impl FitError {
    /// Whether the user's input is at fault (exit 2). A search that finds no
    /// finite objective is a failed fit (its input may be well formed), and
    /// a data file that exists but cannot be read an I/O failure (exit 1).
    pub fn is_input(&self) -> bool {
        match self {
            FitError::NoFiniteObjective { .. } => false,
            FitError::Data(DataError::Read { kind, .. }) => crate::diagnostics::io_error_is_input(*kind),
            _ => true,
        }
    }

    /// Whether the model failed the fit (no finite objective), rather than
    /// the input or the disk.
    pub fn is_model_failure(&self) -> bool {
        matches!(self, FitError::NoFiniteObjective { .. })
    }
}

/// Refuses an output folder that exists as something else than a folder
/// (checked before the fit, which may take minutes).
pub fn check_out_folder(dir: &std::path::Path) -> Result<(), FitError> {
    let is_folder = std::fs::metadata(dir).is_ok_and(|m| m.is_dir());
    if std::fs::symlink_metadata(dir).is_ok() && !is_folder {
        return Err(FitError::OutNotAFolder(dir.to_path_buf()));
    }
    Ok(())
}

/// Refuses a free parameter that a `--set` (given as `(path, value)`) also fixes.
pub fn check_not_set(free: &[Free], set: &[(String, String)]) -> Result<(), FitError> {
    for f in free {
        if let Some((path, value)) = set.iter().find(|(p, _)| *p == f.path) {
            return Err(FitError::FreeAlsoSet { path: path.clone(), value: value.clone() });
        }
    }
    Ok(())
}

/// Parses `PATH=LO..HI`.
pub fn parse_free(spec: &str) -> Result<Free, FitError> {
    let syntax = || FitError::FreeSyntax(spec.to_string());
    let (path, range) = spec.split_once('=').ok_or_else(syntax)?;
    let (lo, hi) = range.split_once("..").ok_or_else(syntax)?;
    let path = path.trim().to_string();
    if path.is_empty() {
        return Err(syntax());
    }
    let num = |t: &str| match t.trim().parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(FitError::FreeNumber { path: path.clone(), text: t.trim().to_string() }),
    };
    let (low, high) = (num(lo)?, num(hi)?);
    if !(low < high) {
        return Err(FitError::FreeOrder { path, low, high });
    }
    Ok(Free { path, low, high })
}

/// Checks the free parameters against the configuration: known, real,
/// given once, and valid at both bounds.
fn check_free(config: &Config, free: &[Free]) -> Result<(), FitError> {
    if free.is_empty() {
        return Err(FitError::NoFree);
    }
    // A path given twice is said first: it is the mistake in the command
    // line whatever the path is.
    for (i, f) in free.iter().enumerate() {
        if free[..i].iter().any(|g| g.path == f.path) {
            return Err(FitError::FreeTwice { path: f.path.clone() });
        }
    }
    for f in free {
        let kind = match config.get(&f.path) {
            None => {
                let paths = config.paths();
                let hint = crate::diagnostics::nearest(&f.path, paths.iter().map(String::as_str))
                    .map(|s| format!(" (did you mean `{s}`?)"))
                    .unwrap_or_default();
                return Err(FitError::FreeUnknown { path: f.path.clone(), hint });
            }
            Some(toml::Value::Float(_)) => None,
            Some(toml::Value::Integer(_)) => Some("an integer"),
            Some(toml::Value::Boolean(_)) => Some("a boolean"),
            Some(toml::Value::String(_)) => Some("a string"),
            Some(_) => Some("a table or list"),
        };
        if let Some(kind) = kind {
            return Err(FitError::FreeNotReal { path: f.path.clone(), kind });
        }
        check_bounds(config, f)?;
    }
    Ok(())
}

/// A real setting: the configuration must be valid at both bounds.
fn check_bounds(config: &Config, f: &Free) -> Result<(), FitError> {
    for value in [f.low, f.high] {
        let mut c = config.clone();
        let bad = |source: ConfigError| FitError::FreeBound { path: f.path.clone(), value, source: Box::new(source) };
        c.set(&f.path, toml::Value::Float(value)).map_err(bad)?;
        c.validate().map_err(bad)?;
    }
    Ok(())
}

/// What a fit is asked to do.
#[derive(Debug, Clone)]
pub struct FitRequest {
    pub config: Config,
    pub data: PathBuf,
    pub free: Vec<Free>,
    pub replicates: u32,
    pub seed: u64,
    pub budget: Budget,
}

/// One fitted parameter with its 95 % range (the objective's profile and
/// the fit's Monte Carlo error, `ci`).
#[derive(Debug, Clone, PartialEq)]
pub struct Fitted {
    pub free: Free,
    pub value: f64,
    pub low: f64,
    pub high: f64,
    /// The range reaches the search bound on that side (the data do not
    /// bound the parameter there).
    pub low_at_bound: bool,
    pub high_at_bound: bool,
    /// The fitted value under each of the `ci::SEED_REFITS` other sets of
    /// seeds (their spread is the Monte Carlo part of the range).
    pub refits: Vec<f64>,
}

/// A fit's answer.
#[derive(Debug, Clone)]
pub struct FitResult {
    pub parameters: Vec<Fitted>,
    /// The weighted sum of squares at the fit, and the best of the start.
    pub objective: f64,
    pub start_objective: f64,
    /// The rise of the objective that bounds the 95 % ranges.
    pub threshold: f64,
    /// Residual RMS per measure (data - model mean, in the measure's units).
    pub residual_rms: Vec<(String, f64)>,
    /// Values fitted, objective evaluations, jobs run (evaluations × R).
    pub values: usize,
    pub evaluations: usize,
    pub jobs: usize,
    pub replicates: u32,
    pub seed: u64,
    pub data: Data,
    /// The configuration at the fitted values (full protocol).
    pub config: Config,
    /// Start points whose objective is infinite, and why at the first of
    /// them (a point as `path = value, ...`).
    pub infinite_starts: usize,
    pub first_infinite: Option<(String, Infinite)>,
    /// The model's mean at every data point of each measure.
    pub model: Vec<Vec<f64>>,
}

/// Fits `req.free` to the data.
pub fn fit(req: &FitRequest) -> Result<FitResult, FitError> {
    if !(1..=MAX_REPLICATES).contains(&req.replicates) {
        return Err(FitError::Replicates(req.replicates));
    }
    check_free(&req.config, &req.free)?;
    let job = Job::new(req.config.clone())?;
    let data = data::load(&req.data, &job)?;
    let k = req.free.len();
    if data.len() <= k {
        return Err(FitError::TooFewValues { file: req.data.clone(), values: data.len(), free: k });
    }
    let objective = Objective::new(req.config.clone(), &req.free, &data, req.replicates, req.seed, job.strides);
    let searched = search::search(&objective, &req.budget, req.seed);
    let infinite: Vec<&search::Found> = searched.starts.iter().filter(|s| !s.sse.is_finite()).collect();
    let why = |f: &search::Found| {
        let x: Vec<f64> = req.free.iter().zip(&f.u).map(|(p, &u)| p.value(u)).collect();
        let why = objective.evaluate(&x).err().unwrap_or(Infinite::Overflow);
        (describe_point(&req.free, &x), why)
    };
    let first_infinite = infinite.first().map(|f| why(f));
    let best = searched.best;
    if !best.sse.is_finite() {
        let (at, why) = first_infinite.expect("the best start is infinite, so every start is");
        return Err(FitError::NoFiniteObjective { points: searched.starts.len(), at, why });
    }
    let rise = ci::threshold(best.sse, data.len(), k);
    let profile = ci::ranges(&objective, &best, rise);
    let refits = ci::refits(&objective, &best, req.budget.iterations);
    let refit_optima: Vec<search::Found> = refits.iter().map(|(f, _)| f.clone()).collect();
    let mc = ci::monte_carlo(&best, &refit_optima);
    let sides: Vec<(ci::Side, ci::Side)> = profile
        .iter()
        .enumerate()
        .map(|(j, &(lo, hi))| (ci::widened(best.u[j], lo, mc[j]), ci::widened(best.u[j], hi, mc[j])))
        .collect();
    let parameters = req
        .free
        .iter()
        .zip(&sides)
        .zip(&best.u)
        .enumerate()
        .map(|(j, ((f, (lo, hi)), &u))| Fitted {
            free: f.clone(),
            value: f.value(u),
            low: f.value(lo.u),
            high: f.value(hi.u),
            low_at_bound: lo.at_bound,
            high_at_bound: hi.at_bound,
            refits: refit_optima.iter().map(|o| f.value(o.u[j])).collect(),
        })
        .collect::<Vec<_>>();
    let x: Vec<f64> = parameters.iter().map(|p| p.value).collect();
    let nan_model = || data.measures.iter().map(|m| vec![f64::NAN; m.points.len()]).collect();
    let model = objective.model_means(&x).unwrap_or_else(nan_model);
    let residual_rms = residual_rms(&data, &model);
    let mut config = objective.config_at(&x, job.strides)?;
    config.protocol.strides = req.config.protocol.strides;
    let evaluations = objective.evaluations() + refits.iter().map(|(_, e)| e).sum::<usize>();
    let start_objective = searched.starts.iter().map(|s| s.sse).fold(f64::INFINITY, f64::min);
    Ok(FitResult {
        parameters,
        objective: best.sse,
        start_objective,
        threshold: rise,
        residual_rms,
        values: data.len(),
        evaluations,
        jobs: evaluations * req.replicates as usize,
        replicates: req.replicates,
        seed: req.seed,
        data,
        config,
        model,
        infinite_starts: infinite.len(),
        first_infinite,
    })
}

/// A point of the search as the user wrote the free parameters: `path = value, ...`.
fn describe_point(free: &[Free], x: &[f64]) -> String {
    let parts: Vec<String> =
        free.iter().zip(x).map(|(f, v)| format!("{} = {}", f.path, crate::report::format::number(*v))).collect();
    parts.join(", ")
}

/// The RMS of data - model per measure.
fn residual_rms(data: &Data, model: &[Vec<f64>]) -> Vec<(String, f64)> {
    data.measures
        .iter()
        .zip(model)
        .map(|(m, y)| {
            let ss: f64 = m.points.iter().zip(y).map(|(p, y)| (p.value - y) * (p.value - y)).sum();
            (m.column.clone(), (ss / m.points.len() as f64).sqrt())
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn free_parameters_parse_and_bad_ones_say_why() {
        let f = parse_free("learner.learning_rate=1e-5..1e-3").unwrap();
        assert_eq!(f, Free { path: "learner.learning_rate".into(), low: 1e-5, high: 1e-3 });
        assert!(f.log());
        assert!((f.value(0.5) - 1e-4).abs() < 1e-12);
        let lin = parse_free("a.b=-1..1").unwrap();
        assert!(!lin.log());
        assert_eq!(lin.value(0.75), 0.5);
        let msg = |s: &str| parse_free(s).unwrap_err().to_string();
        assert_eq!(
            msg("learner.learning_rate"),
            "--free `learner.learning_rate`: expected PATH=LO..HI, e.g. learner.learning_rate=1e-5..1e-3"
        );
        assert_eq!(msg("a=1..x"), "--free a: `x` is not a number");
        assert_eq!(msg("a=2..1"), "--free a=2..1: the lower bound must be below the upper one");
        let c = Config::default();
        let check = |s: &str| check_free(&c, &[parse_free(s).unwrap()]).unwrap_err().to_string();
        assert_eq!(
            check("learner.learning_rat=1..2"),
            "--free learner.learning_rat: unknown setting (did you mean `learner.learning_rate`?)"
        );
        assert_eq!(
            check("learner.memory_length=13..40"),
            "--free learner.memory_length: the setting is an integer, not a real number; only real-valued settings can be fitted"
        );
        assert!(
            check("learner.exploration_std=-1..1")
                .starts_with("--free learner.exploration_std: the bound -1 is not a valid value: ")
        );
        let twice = [parse_free("a.b=1..2").unwrap(), parse_free("a.b=1..3").unwrap()];
        assert_eq!(check_free(&c, &twice).unwrap_err().to_string(), "--free a.b is given twice");
        assert_eq!(
            check_free(&c, &[]).unwrap_err().to_string(),
            "no free parameter: give at least one --free PATH=LO..HI, e.g. learner.learning_rate=1e-5..1e-3"
        );
    }

    #[test]
    fn a_free_parameter_a_set_fixes_and_an_out_that_is_a_file_are_refused() {
        let free = [parse_free("learner.learning_rate=1e-5..1e-3").unwrap()];
        let set = |p: &str| vec![(p.to_string(), "2e-4".to_string())];
        assert!(check_not_set(&free, &set("learner.exploration_std")).is_ok());
        let e = check_not_set(&free, &set("learner.learning_rate")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "--free learner.learning_rate is also fixed by --set learner.learning_rate=2e-4: a fitted setting takes \
             its values from the search; remove one of them"
        );
        assert!(e.is_input());
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("taken");
        std::fs::write(&file, "x").unwrap();
        assert!(check_out_folder(dir.path()).is_ok() && check_out_folder(&dir.path().join("new")).is_ok());
        assert_eq!(
            check_out_folder(&file).unwrap_err().to_string(),
            format!(
                "--out {}: exists and is not a folder; fit.json, fit.parquet and the figures go into a folder",
                file.display()
            )
        );
        let none = FitError::NoFiniteObjective {
            points: 3,
            at: "x = 1".into(),
            why: Infinite::Fell { fell: 2, of: 2, stride: 1 },
        };
        assert!(!none.is_input(), "a failed fit, exit 1");
        assert_eq!(
            none.to_string(),
            "no fit: the objective is infinite at every point searched (3 start points and the local searches from \
             the best of them); at the first start point, x = 1: 2 of 2 replicates fell (the first at stride 1); a \
             parameter set at which a replicate falls costs infinity. Narrow or move the --free bounds, or change \
             the configuration, so that the model walks the data's strides"
        );
    }
}
