//! `gaitsweep._gaitsweep`: the compiled module of the Python package. Each
//! function is the body of a command of the command line (`cli::api`, the
//! code the command itself runs), so that a notebook gets the same folder,
//! bytes and messages; the Python layer (`python/gaitsweep/`) converts the
//! arguments and builds the DataFrames. Results cross as JSON text (the
//! object a command's `--json` prints) and tables as Parquet, in a file or
//! in memory, never as lists of numbers.
//!
//! The interpreter is detached while the engine works (other Python
//! threads run); `run` and `locate` also stop cleanly on Ctrl-C
//! (`drive.rs`). Errors: `errors.rs`.

mod drive;
mod errors;

use std::ffi::OsString;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use gaitsweep::cli::api::{self, FitArgs, LocateRequest, RunRequest, SpecSource};
use gaitsweep::cli::{CliError, ConfigArgs};
use gaitsweep::export::parquet_bytes;
use gaitsweep::landscape::LandscapeRequest;
use gaitsweep::optimum::OptimumRequest;
use gaitsweep::sweep::store::Store;
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pyo3::types::PyBytes;

use drive::{Counter, Counts, Driven, drive};
use errors::{Failed, guarded};

/// The sweep spec: the file `spec`, or the TOML `text` standing for it.
fn spec_source(spec: PathBuf, text: Option<String>) -> SpecSource {
    match text {
        Some(text) => SpecSource::Text { text, path: spec },
        None => SpecSource::File(spec),
    }
}

/// A table as Parquet bytes, for Python.
fn table_bytes<'py>(
    py: Python<'py>,
    table: &gaitsweep::export::Table,
    meta: &[(String, String)],
) -> PyResult<Bound<'py, PyBytes>> {
    let bytes = parquet_bytes(table, meta).map_err(|e| Failed::from(CliError::failure(e.to_string())))?;
    Ok(PyBytes::new(py, &bytes))
}

/// The `gaitsweep` command: the command line run on `argv` (the program's
/// name first); returns its exit code. A panic (a bug) exits 101, as the
/// binary's would.
#[pyfunction]
fn main(py: Python<'_>, argv: Vec<OsString>) -> u8 {
    py.detach(|| std::panic::catch_unwind(|| gaitsweep::cli::run_from(argv)).unwrap_or(101))
}

/// `plan --json`.
#[pyfunction]
#[pyo3(signature = (spec, text, set, threads, yes))]
fn plan(
    py: Python<'_>,
    spec: PathBuf,
    text: Option<String>,
    set: Vec<String>,
    threads: Option<usize>,
    yes: bool,
) -> PyResult<String> {
    let source = spec_source(spec, text);
    guarded(|| {
        let v = py.detach(|| api::plan_json(&source, &set, yes, threads)).map_err(Failed::from)?;
        Ok(v.to_string())
    })
}

/// What a run gives Python: the merged summary's path, or (a run that
/// merged nothing) the summary's columns as Parquet bytes without rows;
/// and the warning about damaged journal lines the command line prints.
type RunOutcome<'py> = (Option<PathBuf>, Option<Bound<'py, PyBytes>>, Option<String>);

/// `run`: the sweep run or resumed into its folder as the command runs it.
#[pyfunction]
#[pyo3(signature = (spec, text, set, out, threads, shard, max_jobs, fresh, yes, progress))]
#[allow(clippy::too_many_arguments)] // the Python function's keyword arguments
fn run<'py>(
    py: Python<'py>,
    spec: PathBuf,
    text: Option<String>,
    set: Vec<String>,
    out: Option<PathBuf>,
    threads: Option<usize>,
    shard: Option<String>,
    max_jobs: Option<usize>,
    fresh: bool,
    yes: bool,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<RunOutcome<'py>> {
    let request = RunRequest { spec: spec_source(spec, text), set, yes, out, threads, shard, fresh, max_jobs };
    guarded(|| {
        let setup = py.detach(|| request.setup()).map_err(Failed::from)?;
        let (stop, counts) = (AtomicBool::new(false), Counts::for_this_thread());
        let Driven { out, raised } = drive(py, &stop, &counts, progress.as_ref(), || {
            gaitsweep::sweep::run::run(&setup.loaded, &setup.model, &setup.opts, &mut Counter(&counts), &stop)
        })?;
        let r = out.map_err(|e| Failed::from(CliError::from(e)));
        if let Some(e) = raised {
            return Err(match r {
                Ok(r) if e.is_instance_of::<PyKeyboardInterrupt>(py) => PyKeyboardInterrupt::new_err(format!(
                    "interrupted; call gaitsweep.run again with the same arguments to resume ({} jobs left)",
                    r.jobs_in_shard - r.already_done - r.ran
                )),
                _ => e,
            });
        }
        let r = r?;
        let warning = api::skipped_warning(&r.skipped);
        if r.merged.is_some() {
            return Ok((Some(Store::new(&setup.opts.out).summary_path()), None, warning));
        }
        let empty = setup.empty_summary().map_err(Failed::from)?;
        Ok((None, Some(table_bytes(py, &empty, &[])?), warning))
    })
}

/// `locate`: the search run or resumed into its folder; returns the path
/// of `thresholds.parquet`.
#[pyfunction]
#[pyo3(signature = (spec, text, set, out, threads, fresh))]
fn locate(
    py: Python<'_>,
    spec: PathBuf,
    text: Option<String>,
    set: Vec<String>,
    out: Option<PathBuf>,
    threads: Option<usize>,
    fresh: bool,
) -> PyResult<PathBuf> {
    let request = LocateRequest { spec: spec_source(spec, text), set, out, threads, fresh };
    guarded(|| {
        let setup = py.detach(|| request.setup()).map_err(Failed::from)?;
        let (stop, counts) = (AtomicBool::new(false), Counts::for_this_thread());
        let Driven { out, raised } = drive(py, &stop, &counts, None, || {
            gaitsweep::search::locate(
                &setup.loaded,
                &setup.model,
                &setup.opts,
                &mut |_: usize, _: usize, _: usize| {},
                &stop,
            )
        })?;
        if let Some(e) = raised {
            return Err(e);
        }
        let r = out.map_err(|e| Failed::from(CliError::from(e)))?;
        if r.interrupted {
            // Only a stop flag interrupts a search, and only an error sets it.
            return Err(PyKeyboardInterrupt::new_err("interrupted; call gaitsweep.locate again to resume"));
        }
        Ok(setup.opts.out.join("thresholds.parquet"))
    })
}

/// `simulate --json`, and with `trace` the per-stride records as the
/// Parquet bytes `--trace` writes.
#[pyfunction]
#[pyo3(signature = (config, preset, protocol, set, seed, strides, trace))]
#[allow(clippy::too_many_arguments)] // the Python function's keyword arguments
fn simulate<'py>(
    py: Python<'py>,
    config: Option<PathBuf>,
    preset: Option<String>,
    protocol: Option<String>,
    set: Vec<String>,
    seed: u64,
    strides: Option<usize>,
    trace: bool,
) -> PyResult<(String, Option<Bound<'py, PyBytes>>)> {
    let args = ConfigArgs { config, preset, protocol, set };
    guarded(|| {
        let sim = py
            .detach(|| api::simulate_job(api::simulate_config(&args, strides)?, seed, trace))
            .map_err(Failed::from)?;
        let records = match sim.trace() {
            Some((table, meta)) => Some(table_bytes(py, &table, &meta)?),
            None => None,
        };
        Ok((sim.json().to_string(), records))
    })
}

/// `fit --json` (and with `out` the files `--out` writes), and the warning
/// the command line prints about start points without a finite objective.
#[pyfunction]
#[pyo3(signature = (data, free, config, preset, protocol, set, replicates, seed, start_points, max_iters, out))]
#[allow(clippy::too_many_arguments)] // the Python function's keyword arguments
fn fit(
    py: Python<'_>,
    data: PathBuf,
    free: Vec<String>,
    config: Option<PathBuf>,
    preset: Option<String>,
    protocol: Option<String>,
    set: Vec<String>,
    replicates: u32,
    seed: u64,
    start_points: Option<usize>,
    max_iters: Option<u64>,
    out: Option<PathBuf>,
) -> PyResult<(String, Option<String>)> {
    let budget = gaitsweep::fit::Budget::default();
    let args = FitArgs {
        data,
        config: ConfigArgs { config, preset, protocol, set },
        free,
        replicates,
        seed,
        start_points: start_points.unwrap_or(budget.start_points),
        max_iters: max_iters.unwrap_or(budget.iterations),
        out,
        json: true,
    };
    guarded(|| {
        let (r, _) = py
            .detach(|| {
                api::global_pool()?;
                api::fitted(&args)
            })
            .map_err(Failed::from)?;
        let warning = api::infinite_starts_warning(&r, args.start_points);
        Ok((gaitsweep::fit::output::fit_json(&r).to_string(), warning))
    })
}

/// `optimum --json` (and with `landscape` the landscape written there).
#[pyfunction]
#[pyo3(signature = (
    config, preset, protocol, set, belt1, belt2, learn_strides, seed, max_iters, landscape, landscape_points,
    landscape_step
))]
#[allow(clippy::too_many_arguments)] // the Python function's keyword arguments
fn optimum(
    py: Python<'_>,
    config: Option<PathBuf>,
    preset: Option<String>,
    protocol: Option<String>,
    set: Vec<String>,
    belt1: f64,
    belt2: f64,
    learn_strides: usize,
    seed: u64,
    max_iters: u64,
    landscape: Option<PathBuf>,
    landscape_points: usize,
    landscape_step: f64,
) -> PyResult<String> {
    let args = ConfigArgs { config, preset, protocol, set };
    let req = OptimumRequest { speeds: [belt1, belt2], learn_strides, seed, max_iters };
    let walk = LandscapeRequest { points: landscape_points, step: landscape_step, max_iters };
    guarded(|| {
        let answer = py.detach(|| -> Result<String, Failed> {
            api::global_pool()?;
            let config = args.resolve()?;
            let (c, l) = api::optimum_answer(&config, &req, landscape.as_deref().map(|dir| (dir, &walk)))?;
            Ok(api::optimum_value(&c, l.as_ref()).to_string())
        })?;
        Ok(answer)
    })
}

/// `report`: the statistics and figures of a sweep's folder (the boundary
/// of a search's, a design's sensitivity indices of `measures`) written
/// into `folder/report`; returns that folder. `conditions` are the
/// `--curve` and the `--where` texts.
#[pyfunction]
#[pyo3(signature = (folder, noise, rate, conditions, lock_threshold, measures))]
fn report(
    py: Python<'_>,
    folder: PathBuf,
    noise: Option<String>,
    rate: Option<String>,
    conditions: (Vec<String>, Vec<String>),
    lock_threshold: Option<f64>,
    measures: Vec<String>,
) -> PyResult<PathBuf> {
    let (curves, wheres) = conditions;
    guarded(|| {
        py.detach(|| {
            let opts = api::report_options(noise, rate, (&curves, &wheres), lock_threshold, measures)?;
            api::write_report(&folder, &opts).map(|_| ())
        })
        .map_err(Failed::from)?;
        Ok(folder.join("report"))
    })
}

#[pymodule]
mod _gaitsweep {
    #[pymodule_export]
    use super::errors::BadInput;
    #[pymodule_export]
    use super::{fit, locate, main, optimum, plan, report, run, simulate};

    #[pymodule_init]
    fn init(m: &pyo3::Bound<'_, pyo3::types::PyModule>) -> pyo3::PyResult<()> {
        use pyo3::types::PyModuleMethods;
        m.add("__version__", env!("CARGO_PKG_VERSION"))
    }
}
