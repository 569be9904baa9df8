//! How a command's error reaches Python: the command line's rule for whose
//! an error is (its exit code) decides the exception, and the message is
//! the one the command line prints after `error: `.
//!
//! * exit code 2, the user's input (a spec, an option, a folder to fix):
//!   `gaitsweep.BadInput`, a `ValueError`;
//! * exit code 1, a failure: `OSError` (the file system: a file that
//!   cannot be written, a folder in a state a run must not touch, threads
//!   that cannot start), except the model's own failures (an optimum that
//!   falls, a solver that finds no point), which are a `RuntimeError`;
//! * a panic (a bug): a `RuntimeError` that says so, never pyo3's
//!   `PanicException`, which is a `BaseException` that `except Exception`
//!   does not catch.

use std::any::Any;
use std::panic::AssertUnwindSafe;

use gaitsweep::cli::CliError;
use gaitsweep::cli::api::FittedError;
use gaitsweep::landscape::LandscapeError;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(
    gaitsweep,
    BadInput,
    PyValueError,
    "The user's input is wrong (a spec, an argument, a folder): the message is the command line's, which names the \
     file, key or value and what would be valid."
);

/// What exit code 1 stands for in a command's error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Failure {
    /// The file system (or the operating system: threads).
    Os,
    /// The model's own numerics.
    Model,
}

/// A command's error on its way to Python.
#[derive(Debug)]
pub struct Failed {
    pub error: CliError,
    pub failure: Failure,
}

impl From<CliError> for Failed {
    fn from(error: CliError) -> Self {
        Failed { error, failure: Failure::Os }
    }
}

impl From<LandscapeError> for Failed {
    /// `optimum`'s errors: an optimum or a learning run that fails is the
    /// model's failure, not the disk's.
    fn from(e: LandscapeError) -> Self {
        let failure = if matches!(e, LandscapeError::Optimum(_)) { Failure::Model } else { Failure::Os };
        Failed { error: CliError::from(e), failure }
    }
}

impl From<FittedError> for Failed {
    /// `fit`'s errors: a search that finds no finite objective is the
    /// model's failure; the rest as the command line's exit code says.
    fn from(e: FittedError) -> Self {
        let failure = match &e {
            FittedError::Fit(f) if f.is_model_failure() => Failure::Model,
            _ => Failure::Os,
        };
        Failed { error: CliError::from(e), failure }
    }
}

impl From<Failed> for PyErr {
    fn from(f: Failed) -> PyErr {
        // As the command line prints it: the user's input escaped.
        let message = gaitsweep::diagnostics::printable(&f.error.message).into_owned();
        match (f.error.code, f.failure) {
            (2, _) => BadInput::new_err(message),
            (_, Failure::Model) => PyRuntimeError::new_err(message),
            (_, Failure::Os) => PyOSError::new_err(message),
        }
    }
}

/// The exception of a panic's payload.
pub fn panic_error(payload: Box<dyn Any + Send>) -> PyErr {
    let message = payload
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| payload.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "unknown".into());
    PyRuntimeError::new_err(format!("internal error in gaitsweep (a bug; please report it): {message}"))
}

/// Runs `f`, a native function's body, with a panic turned into a
/// `RuntimeError` (see the module doc).
pub fn guarded<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    std::panic::catch_unwind(AssertUnwindSafe(f)).unwrap_or_else(|payload| Err(panic_error(payload)))
}
