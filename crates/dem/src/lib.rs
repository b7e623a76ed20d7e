//! The soft-sphere DEM with particle temperatures (seed Sections 2.2 and 3.2, MODEL.md sections 2-3).
//!
//! Pipeline, one file per stage:
//! * [`particles`]: the particles as a struct of arrays (ids, position, velocity, spin,
//!   temperature, diameter, density, fixed flag; cached mass and inertia).
//! * [`neighbour`]: cell binning with a Verlet skin, spatial re-sorting, the half contact list with
//!   the tangential spring history (kept across rebuilds, keyed by particle ids), and the force
//!   chunks of the parallel pass.
//! * [`batch`]: the touching contacts of a force block as a structure of arrays, for laws that
//!   run them lane by lane (SIMD) with the same bits.
//! * [`contact_law`] (the trait), [`linear_spring`] (Cundall-Strack spring-dashpot with Coulomb
//!   sliding; attractive normal forces clipped to zero), [`liggghts_history`] (the same with
//!   LIGGGHTS's tangential history) and [`contact`] (the laws a solver picks from).
//! * [`isa`]: the force pass compiled for the baseline target and for x86-64-v3 (AVX2, FMA),
//!   chosen at run time, the same bits.
//! * [`drag`] (trait, Ergun/Wen-Yu) and [`heat`] (Gunn, exponential-exact temperature step).
//! * [`coupling`]: the smoothed delta kernel (hat, wall-mirrored), porosity / beta / alpha /
//!   heat fields, gas -> particle interpolation with the same weights.
//! * [`solver`]: [`DemSolver`], forces (each pair force applied to both particles, even chunks
//!   then odd ones: the same bits for any thread count), the Euler and velocity-Verlet
//!   integrators fused into the force pass, sub-stepping, cached kernel stencils.
//! * [`size_draw`]: the deterministic generator and the diameter draw both fills use.
//! * [`deposit`]: a random packing by sequential deposition (drop and roll), the fast fill.
//! * [`bed`]: filling, lattices, saving and loading beds (`bed.dat` in an FMU's resources).
//! * [`unit`](mod@unit): [`DemUnit`], the FMI co-simulation unit `hotbed_dem`.
//! * [`vtk`]: particle snapshots.
//! * [`comm`] (what a message layer between ranks gives: [`comm::Comm`]; ranks as threads for
//!   tests) and [`cluster`]: the DEM decomposed over ranks, the threaded run's bits for any
//!   number of them (the windows themselves are `solver/window*.rs`).

pub mod batch;
pub mod bed;
pub mod cluster;
pub mod comm;
pub mod contact;
pub mod contact_law;
pub mod coupling;
pub mod deposit;
pub mod drag;
pub mod heat;
pub mod isa;
pub mod liggghts_history;
pub mod linear_spring;
pub mod neighbour;
pub mod particles;
pub mod size_draw;
pub mod solver;
pub mod unit;
pub mod vec3;
pub mod vtk;

pub use bed::{load_bed, save_bed, BED_RESOURCE};
pub use coupling::{DemFields, GasFields, Kernel};
pub use particles::Particles;
pub use solver::{scene_contact_time, tenth_tc_substeps, DemParams, DemSolver};
pub use unit::DemUnit;

/// Why the DEM refused: each message names the particle, field, cell, file or number involved.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DemError {
    /// Bad settings (time step, kernel, particles outside the box).
    #[error("DEM setup: {0}")]
    Setup(String),
    /// A communication step that is not a whole number of DEM steps.
    #[error("DEM step: {0}")]
    Step(String),
    /// Bad input field value.
    #[error("DEM input: {0}")]
    Input(String),
    /// An overlap beyond the limit.
    #[error("DEM overlap: {0}")]
    Overlap(String),
    /// A particle left the box.
    #[error("DEM particle lost: {0}")]
    Escaped(String),
    /// A bed file could not be read or written.
    #[error("DEM bed file {file}: {why}")]
    File { file: String, why: String },
    /// A long stage stopped on request (a signal), after writing its checkpoint.
    #[error("{0}")]
    Stopped(String),
}
