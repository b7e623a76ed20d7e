//! Bench-only switches that turn the DEM's skips off, so `hotbed bench skips` can time the
//! full model against each skip on the same scene. Process-wide (in-process runs only: an FMU
//! library holds its own copy), off by default; nothing but the bench sets them.
//!
//! * [`set_full_fixed`]: particles marked fixed take the full path: neighbour list with the
//!   fixed-fixed pairs and walls, force passes and the integrator every DEM step (they do not
//!   move: their inverse mass is 0), and the kernel stencils recomputed every step. The skip:
//!   a scene of fixed particles only does none of it, and maps them to the grid once.
//! * [`set_rebuild_every_step`]: the neighbour list is rebuilt at every DEM step instead of
//!   only once some particle moved more than half the skin.

use std::sync::atomic::{AtomicBool, Ordering};

static FULL_FIXED: AtomicBool = AtomicBool::new(false);
static REBUILD_EVERY_STEP: AtomicBool = AtomicBool::new(false);

/// Fixed particles take the full path (bench only).
pub fn set_full_fixed(on: bool) {
    FULL_FIXED.store(on, Ordering::Relaxed);
}
pub fn full_fixed() -> bool {
    FULL_FIXED.load(Ordering::Relaxed)
}

/// Rebuild the neighbour list at every DEM step (bench only).
pub fn set_rebuild_every_step(on: bool) {
    REBUILD_EVERY_STEP.store(on, Ordering::Relaxed);
}
pub fn rebuild_every_step() -> bool {
    REBUILD_EVERY_STEP.load(Ordering::Relaxed)
}
