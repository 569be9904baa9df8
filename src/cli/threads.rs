//! The threads of every command: rayon's global pool (which `fit` and
//! `optimum --landscape` compute on) is built here, before any command
//! runs, with a count checked as `run --threads` is: rayon would otherwise
//! start as many threads as `RAYON_NUM_THREADS` asks, unchecked (100,000
//! threads turned a fit of a hundredth of a second into minutes). `run`,
//! `locate` and `plan` build their own pools of `--threads` workers.

use super::CliError;
use crate::sweep::run::{MAX_THREADS, MAX_THREADS_PER_CORE, RunError, check_threads, cores};

/// The variable rayon reads.
pub const VARIABLE: &str = "RAYON_NUM_THREADS";

/// Why the thread count of the environment is refused.
#[derive(Debug, thiserror::Error)]
pub enum ThreadsError {
    #[error("{VARIABLE}={0:?}: must be a whole number of threads (0 or unset: one per core)")]
    NotANumber(String),
    #[error(
        "{VARIABLE}={threads}: at most {max} ({MAX_THREADS_PER_CORE} per core of this machine's {cores}, and never \
         more than {MAX_THREADS}), as for --threads"
    )]
    TooMany { threads: usize, max: usize, cores: usize },
    #[error("cannot start {threads} threads: {source}")]
    Start { threads: usize, source: rayon::ThreadPoolBuildError },
}

impl From<ThreadsError> for CliError {
    fn from(e: ThreadsError) -> Self {
        match e {
            ThreadsError::Start { .. } => CliError::failure(e.to_string()),
            _ => CliError::input(e.to_string()),
        }
    }
}

/// The global pool's size: `RAYON_NUM_THREADS` if set (0 or empty: one
/// per core, as rayon reads it), else one per core; at most what
/// `--threads` may be.
pub fn pool_size(variable: Option<&std::ffi::OsStr>) -> Result<usize, ThreadsError> {
    let text = match variable {
        None => return Ok(cores()),
        Some(v) => v.to_string_lossy(),
    };
    let threads = match text.trim() {
        "" => 0,
        t => t.parse::<usize>().map_err(|_| ThreadsError::NotANumber(text.to_string()))?,
    };
    if threads == 0 {
        return Ok(cores());
    }
    match check_threads(threads) {
        Ok(()) => Ok(threads),
        Err(RunError::TooManyThreads { max, cores, .. }) => Err(ThreadsError::TooMany { threads, max, cores }),
        Err(_) => Ok(threads),
    }
}

/// Builds rayon's global pool with [`pool_size`] threads, once per
/// process: the binary calls it once, the Python package before each
/// function that computes on the pool (a refused count can be corrected
/// in `os.environ` and the call repeated).
pub fn global_pool() -> Result<(), CliError> {
    static BUILT: std::sync::Mutex<bool> = std::sync::Mutex::new(false);
    let mut built = BUILT.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    if *built {
        return Ok(());
    }
    let threads = pool_size(std::env::var_os(VARIABLE).as_deref())?;
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()
        .map_err(|source| ThreadsError::Start { threads, source })?;
    *built = true;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_environments_thread_count_is_bounded_as_threads_is() {
        let size = |v: &str| pool_size(Some(std::ffi::OsStr::new(v)));
        assert_eq!(pool_size(None).unwrap(), cores());
        assert_eq!(size("3").unwrap(), 3);
        assert_eq!(size(" 7 ").unwrap(), 7);
        assert_eq!(size("0").unwrap(), cores());
        assert_eq!(size("").unwrap(), cores());
        let max = (64 * cores()).min(4096);
        assert_eq!(size(&max.to_string()).unwrap(), max);
        assert_eq!(
            size("100000").unwrap_err().to_string(),
            format!(
                "RAYON_NUM_THREADS=100000: at most {max} (64 per core of this machine's {}, and never more than 4096), \
                 as for --threads",
                cores()
            )
        );
        assert_eq!(
            size("lots").unwrap_err().to_string(),
            "RAYON_NUM_THREADS=\"lots\": must be a whole number of threads (0 or unset: one per core)"
        );
        assert_eq!(size("-1").unwrap_err().to_string(), size("-1").unwrap_err().to_string());
        assert!(matches!(size("-1"), Err(ThreadsError::NotANumber(_))));
    }
}
