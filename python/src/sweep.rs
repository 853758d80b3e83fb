//! `stride.sweep`: the `[sweep]` study of the Chapter 3 walker (a grid of parameters solved by
//! continuation, branches in parallel), as `stride sweep` runs it, with progress reported to a
//! Python callback and Ctrl-C honoured.
//!
//! The branches run on a worker thread (a rayon pool) while the calling thread, with the GIL
//! released between polls, collects finished points, calls the progress callback and checks for
//! signals. On `KeyboardInterrupt` the branches that have not started are skipped, the running
//! ones finish, and the finished points are returned with `interrupted = True`.

use crate::errors;
use crate::problem::NativeProblem;
use pyo3::exceptions::PyKeyboardInterrupt;
use pyo3::prelude::*;
use pythonize::{depythonize, pythonize};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError};
use std::sync::Mutex;
use std::time::Duration;
use stride::check::FieldError;
use stride::studies::sweep::{run_branches, BranchSelection, Grid, PointResult, SweepSpec};

/// How often the calling thread wakes to report progress and check for signals.
const POLL: Duration = Duration::from_millis(50);

/// What a sweep returns to Python: the finished points in grid order (each the record of
/// `points.json`), whether it was interrupted, and the number of grid points.
type SweepReturn<'py> = (Bound<'py, PyAny>, bool, usize);

/// Runs the sweep `spec` (a dict laid out like a `[sweep]` table; `None`: the problem's own)
/// on the flat-foot problem with `threads` workers (`None`: one per core). `progress(done,
/// total)` is called after each finished point.
#[pyfunction]
#[pyo3(signature = (problem, spec=None, threads=None, progress=None))]
pub fn sweep<'py>(
    py: Python<'py>,
    problem: &NativeProblem,
    spec: Option<Bound<'py, PyAny>>,
    threads: Option<usize>,
    progress: Option<Bound<'py, PyAny>>,
) -> PyResult<SweepReturn<'py>> {
    let flat = problem.flat_foot(py, "sweep")?;
    let spec: SweepSpec = match spec {
        Some(s) => {
            depythonize(&s).map_err(|e| errors::input(py, format!("sweep: {e}"), Some("sweep")))?
        }
        None => flat.sweep.clone().ok_or_else(|| {
            errors::input(
                py,
                format!(
                    "{}: no [sweep] table (give continuation and axes)",
                    problem.origin
                ),
                Some("sweep"),
            )
        })?,
    };
    let grid = Grid::for_problem(&spec, &flat.spec).map_err(|FieldError { field, message }| {
        errors::input(py, format!("{field} {message}"), Some(&field))
    })?;
    let pool = match threads {
        Some(0) => {
            return Err(errors::input(
                py,
                "threads must be at least 1",
                Some("threads"),
            ))
        }
        Some(n) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(n)
                .build()
                .map_err(|e| errors::input(py, format!("threads: {e}"), Some("threads")))?,
        ),
        None => None,
    };
    let total = grid.len();
    let stop = AtomicBool::new(false);
    let (sender, receiver) = channel::<PointResult>();
    let receiver = Mutex::new(receiver);
    let mut found: Vec<PointResult> = Vec::with_capacity(total);
    let mut interrupted = false;
    let mut failure: Option<PyErr> = None;
    std::thread::scope(|scope| {
        let (spec, grid, stop) = (&flat.spec, &grid, &stop);
        let pool = pool.as_ref();
        scope.spawn(move || {
            let emit = |r: PointResult| {
                // The receiver outlives the worker; a send cannot fail before it returns.
                let _ = sender.send(r);
            };
            let select = BranchSelection {
                owns: &|_| true,
                done: &|_, _| None,
                stop: &|| stop.load(Ordering::Relaxed),
            };
            let work = || run_branches(spec, grid, &select, &emit);
            match pool {
                Some(p) => p.install(work),
                None => work(),
            }
        });
        // A KeyboardInterrupt (from a signal check, or raised inside the callback) stops the
        // sweep and keeps its points; any other exception of the callback is re-raised.
        let mut stop_on = |e: PyErr| {
            if e.is_instance_of::<PyKeyboardInterrupt>(py) {
                interrupted = true;
            } else {
                failure.get_or_insert(e);
            }
            stop.store(true, Ordering::Relaxed);
        };
        while let Some(batch) = next_batch(py, &receiver) {
            let before = found.len();
            found.extend(batch);
            if let (Some(callback), true) = (&progress, found.len() > before) {
                if let Err(e) = callback.call1((found.len(), total)) {
                    stop_on(e);
                }
            }
            if let Err(e) = py.check_signals() {
                stop_on(e);
            }
        }
    });
    if let Some(e) = failure {
        return Err(e);
    }
    found.sort_by_key(|r| (r.branch, r.index));
    let records = pythonize(py, &found).map_err(errors::conversion)?;
    Ok((records, interrupted, total))
}

/// The points finished since the last call (waiting up to [`POLL`] with the GIL released), or
/// `None` once the worker has finished and every point has been taken.
fn next_batch(py: Python<'_>, receiver: &Mutex<Receiver<PointResult>>) -> Option<Vec<PointResult>> {
    py.detach(|| {
        let receiver = receiver.lock().unwrap_or_else(|e| e.into_inner());
        let first = match receiver.recv_timeout(POLL) {
            Ok(r) => r,
            Err(RecvTimeoutError::Timeout) => return Some(Vec::new()),
            Err(RecvTimeoutError::Disconnected) => return None,
        };
        Some(std::iter::once(first).chain(receiver.try_iter()).collect())
    })
}
