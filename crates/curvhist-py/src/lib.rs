//! Thin PyO3 bindings of curvhist-core: numpy arrays in, numpy arrays out, no logic.
//!
//! The Python package `curvhist` wraps these in documented classes; `curvhist._core` is private
//! and typed by `python/curvhist/_core.pyi`. Options cross as keyword arguments whose omitted
//! values take the core's `Default` impls ([`defaults`] publishes them, so Python never repeats
//! a default); each option is validated once, in the core. Every heavy call releases the GIL.
//! Every error, the bindings' own argument errors included, is a core [`Error`] turned into a
//! Python exception in [`to_py_error`], the one conversion: `MeshError` for input that cannot
//! be processed, `ValueError` for a bad option or argument ([`Error::class`]).

use curvhist_core::error::ErrorClass;
use curvhist_core::{cancel, Error};
use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use std::sync::mpsc::{self, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

mod arrays;
mod core_mesh;
mod defaults;
mod histogram;
mod normal_filter;
mod primitives;
mod refine;
mod segmentation;

// ---- rayon after fork ------------------------------------------------------------------------
//
// A process forked after a rayon pool started (Python multiprocessing's default on Linux)
// inherits the pool's state but not its threads: using it would hang. So the heavy calls run in
// a pool of this module's own, tagged with the id of the process that built it; a forked child
// sees another id and builds a pool of its own.

static POOL: Mutex<Option<(u32, Arc<rayon::ThreadPool>)>> = Mutex::new(None);

fn process_pool() -> Option<Arc<rayon::ThreadPool>> {
    let pid = std::process::id();
    let mut slot = POOL.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some((owner, pool)) = slot.as_ref() {
        if *owner == pid {
            return Some(Arc::clone(pool));
        }
    }
    let pool = Arc::new(rayon::ThreadPoolBuilder::new().build().ok()?);
    if let Some(inherited) = slot.replace((pid, Arc::clone(&pool))) {
        std::mem::forget(inherited); // its threads live in the parent: never signal or join them
    }
    Some(pool)
}

/// How often a waiting call looks for Ctrl-C: the answer comes within this plus the time the
/// core's loops take to notice (well under the half second a user waits for).
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// Release the GIL and run `work` on this process's rayon pool. Meanwhile this thread looks for
/// signals every [`SIGNAL_POLL`]; on Ctrl-C it asks the core to stop (`cancel::request`), the
/// core returns `Error::Cancelled` and [`to_py_error`] turns that into `KeyboardInterrupt`.
/// When the work ended without seeing the request, the interrupt is handed back to Python.
pub(crate) fn without_gil<T: Send>(py: Python<'_>, work: impl FnOnce() -> T + Send) -> T {
    let Some(pool) = process_pool() else {
        return py.detach(work); // no thread could be started: run on this one
    };
    let (sender, mut receiver) = mpsc::channel();
    let mut interrupted = false;
    let value = pool.in_place_scope(|scope| {
        scope.spawn(move |_| {
            let _ = sender.send(work());
        });
        loop {
            let (back, received) = py.detach(move || {
                let received = receiver.recv_timeout(SIGNAL_POLL);
                (receiver, received)
            });
            receiver = back;
            match received {
                Ok(value) => return Some(value),
                Err(RecvTimeoutError::Timeout) => {
                    if !interrupted && py.check_signals().is_err() {
                        interrupted = true;
                        cancel::request();
                    }
                }
                Err(RecvTimeoutError::Disconnected) => return None, // panicked: re-raised below
            }
        }
    });
    if interrupted && !cancel::reset() {
        // SAFETY: called with the GIL held; it only marks SIGINT as received for Python.
        unsafe { pyo3::ffi::PyErr_SetInterrupt() };
    }
    value.expect("the work sent its value, or the scope re-raised its panic")
}

// ---- errors: the one conversion ----------------------------------------------------------------

create_exception!(_core, MeshError, PyValueError, "The mesh cannot be processed.");

/// The one place a core error becomes a Python exception, by its class (never its text).
pub(crate) fn to_py_error(error: Error) -> PyErr {
    match error.class() {
        ErrorClass::Input => MeshError::new_err(error.to_string()),
        ErrorClass::Argument => PyValueError::new_err(error.to_string()),
        ErrorClass::Cancelled => PyKeyboardInterrupt::new_err("interrupted"),
    }
}

/// `Result` of the core turned into a `PyResult`.
pub(crate) trait IntoPy<T> {
    fn or_raise(self) -> PyResult<T>;
}

impl<T> IntoPy<T> for Result<T, Error> {
    fn or_raise(self) -> PyResult<T> {
        self.map_err(to_py_error)
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MeshError", m.py().get_type::<MeshError>())?;
    m.add("InternalError", m.py().get_type::<PyRuntimeError>())?;
    m.add_function(wrap_pyfunction!(defaults::defaults, m)?)?;
    core_mesh::register(m)?;
    histogram::register(m)?;
    segmentation::register(m)?;
    primitives::register(m)?;
    normal_filter::register(m)?;
    m.add_function(wrap_pyfunction!(refine::split_regions, m)?)?;
    Ok(())
}
