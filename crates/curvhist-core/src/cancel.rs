//! Cancelling a long computation from another thread (Ctrl-C in Python, through the bindings).
//!
//! One flag for the process: [`request`] sets it; the long loops (repair and weld, topology,
//! curvature, histograms, the segmentation recursion, the primitives of the regions) stop early
//! when it is set and their function returns [`Error::Cancelled`] from [`check`]. The caller
//! clears it with [`reset`], which also says whether a computation saw the request (so that a
//! request no loop saw is not lost).
//!
//! A loop looks at the flag once per chunk of [`CHECK_INTERVAL`] items ([`check_every`]): one
//! relaxed atomic load per few thousand items costs nothing measurable, and a few thousand
//! items of the core's slowest loops take well under a millisecond.

use crate::{Error, Result};
use std::sync::atomic::{AtomicBool, Ordering};

static REQUESTED: AtomicBool = AtomicBool::new(false);
static OBSERVED: AtomicBool = AtomicBool::new(false);

/// Ask every running computation to stop.
pub fn request() {
    REQUESTED.store(true, Ordering::SeqCst);
}

/// Whether a stop was asked for (cheap: for the inside of a loop, to skip work).
pub fn is_requested() -> bool {
    REQUESTED.load(Ordering::Relaxed)
}

/// `Err(Error::Cancelled)` when a stop was asked for (the computation then returns it).
pub fn check() -> Result<()> {
    if is_requested() {
        OBSERVED.store(true, Ordering::SeqCst);
        return Err(Error::Cancelled);
    }
    Ok(())
}

/// Items of a loop between two looks at the flag (see [`check_every`]).
pub const CHECK_INTERVAL: usize = 4096;

/// [`check`] at every [`CHECK_INTERVAL`]-th item `index` of a loop, `Ok` at the others.
#[inline]
pub fn check_every(index: usize) -> Result<()> {
    if index % CHECK_INTERVAL == 0 {
        check()
    } else {
        Ok(())
    }
}

/// Clear the request; true when a computation returned [`Error::Cancelled`] for it.
pub fn reset() -> bool {
    REQUESTED.store(false, Ordering::SeqCst);
    OBSERVED.swap(false, Ordering::SeqCst)
}
