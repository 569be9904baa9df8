//! Running the engine from Python as a notebook expects it: the work on a
//! thread of its own while the calling thread waits detached from the
//! interpreter (other Python threads keep running), except for a moment
//! every [`POLL`], when it checks for signals and reports progress.
//!
//! Ctrl-C (a kernel interrupt) is Python's: its handler only marks the
//! signal, and `Python::check_signals` raises `KeyboardInterrupt` on the
//! main thread. Then the engine's stop flag is set, as the command line's
//! Ctrl-C handler sets it (`cli::sweeps::stop_on_ctrl_c`): no job starts
//! after it, and the jobs in flight finish and are recorded; once the
//! engine has returned, the error is raised. A second interrupt while the
//! jobs in flight finish is ignored (in a notebook, ending the process as
//! the command line's second Ctrl-C does would end the kernel).
//!
//! Waiting is `std::thread::park_timeout`, which the work's thread ends
//! early by unparking the caller when it returns (after setting a flag the
//! caller reads, so that the wake is never taken for an early one): no
//! polling latency at the end of a run.

use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::thread::Thread;
use std::time::Duration;

use gaitsweep::sweep::Status;
use gaitsweep::sweep::run::Progress;
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;

use crate::errors::panic_error;

/// How often the waiting thread checks for signals and reports progress.
pub const POLL: Duration = Duration::from_millis(100);

/// The jobs of a run, done and in all, as the engine reports them to
/// the waiting thread `caller`.
#[derive(Debug)]
pub struct Counts {
    caller: Thread,
    started: AtomicBool,
    total: AtomicUsize,
    done: AtomicUsize,
}

impl Counts {
    /// Counts for the current thread, which will wait in [`drive`].
    pub fn for_this_thread() -> Self {
        let (started, total, done) = (AtomicBool::new(false), AtomicUsize::new(0), AtomicUsize::new(0));
        Counts { caller: std::thread::current(), started, total, done }
    }

    /// (done, total) once the run has started.
    fn now(&self) -> Option<(usize, usize)> {
        self.started
            .load(Ordering::SeqCst)
            .then(|| (self.done.load(Ordering::SeqCst), self.total.load(Ordering::SeqCst)))
    }
}

/// The engine's progress, counted for the waiting thread.
pub struct Counter<'a>(pub &'a Counts);

impl Progress for Counter<'_> {
    fn start(&mut self, jobs: usize, already_done: usize) {
        self.0.total.store(jobs, Ordering::SeqCst);
        self.0.done.store(already_done, Ordering::SeqCst);
        self.0.started.store(true, Ordering::SeqCst);
        // Woken, the waiting thread reports the start at once: the jobs
        // found done already, before any job of this run ends.
        self.0.caller.unpark();
    }

    fn job_done(&mut self, _: Status) {
        self.0.done.fetch_add(1, Ordering::SeqCst);
    }

    fn finish(&mut self) {}
}

/// What the work returned, and the Python error raised while it ran (a
/// `KeyboardInterrupt`, or an exception of the progress callable), which
/// set `stop`.
pub struct Driven<T> {
    pub out: T,
    pub raised: Option<PyErr>,
}

/// Runs `work` on a thread of its own, `stop` its stop flag, while this
/// thread (the one `counts` were made on) waits as the module doc says;
/// calls `progress(done, total)` with `counts` when the run starts,
/// whenever they change, and once at the end. A panic of the work is a
/// `RuntimeError` (errors.rs).
pub fn drive<T: Send>(
    py: Python<'_>,
    stop: &AtomicBool,
    counts: &Counts,
    progress: Option<&Bound<'_, PyAny>>,
    work: impl FnOnce() -> T + Send,
) -> PyResult<Driven<T>> {
    let caller = std::thread::current();
    // Set before the caller is woken: `is_finished` turns true only once
    // the thread has ended, a moment after the wake, which would leave the
    // caller to sleep a whole POLL more at the end of every run.
    let returned = AtomicBool::new(false);
    std::thread::scope(|scope| {
        let handle = scope.spawn(|| {
            let out = std::panic::catch_unwind(AssertUnwindSafe(work));
            returned.store(true, Ordering::SeqCst);
            caller.unpark();
            out
        });
        let mut raised: Option<PyErr> = None;
        // After an interrupt the jobs in flight are still reported (a bar
        // shows them finish); after an exception of its own, `progress` is
        // not called again.
        let mut progress = progress;
        let mut shown = None;
        loop {
            let finished = returned.load(Ordering::SeqCst);
            let mut errors = vec![];
            if let Err(e) = py.check_signals() {
                errors.push(e);
            }
            if let Err(e) = report(progress, counts, &mut shown) {
                if !e.is_instance_of::<PyKeyboardInterrupt>(py) {
                    progress = None;
                }
                errors.push(e);
            }
            for e in errors {
                stop.store(true, Ordering::SeqCst);
                raised.get_or_insert(e);
            }
            if finished {
                break;
            }
            py.detach(|| std::thread::park_timeout(POLL));
        }
        match handle.join() {
            Ok(Ok(out)) => Ok(Driven { out, raised }),
            Ok(Err(payload)) | Err(payload) => Err(panic_error(payload)),
        }
    })
}

/// Calls `progress(done, total)` if the counts changed since `shown`.
fn report(progress: Option<&Bound<'_, PyAny>>, counts: &Counts, shown: &mut Option<(usize, usize)>) -> PyResult<()> {
    let (Some(f), Some(now)) = (progress, counts.now()) else {
        return Ok(());
    };
    if *shown != Some(now) {
        f.call1(now)?;
        *shown = Some(now);
    }
    Ok(())
}
