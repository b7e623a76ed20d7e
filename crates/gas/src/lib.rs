//! The gas (or liquid) phase: a compressible, volume-averaged fluid with energy, on the scene's
//! staggered uniform Cartesian grid (seed Sections 2.1 and 3.1, Eqs. 14-22; MODEL.md 1, 2, 4).
//!
//! Layout: `eps`, `rho`, `p`, `T` live at cell centres, the velocity components `u, v, w` on the
//! faces normal to x, y, z. Every field is stored on the padded grid (interior cells plus one
//! ghost layer, see [`layout::Layout`]); face arrays use the index of the cell on the low side of
//! the face.
//!
//! One fluid step (seed order, see [`solver::GasSolver::step`]):
//! 1. energy (Eq. 21): min-mod TVD convection with the mass fluxes of the last step, central
//!    implicit conduction with `k_eff` (Eq. 7), the interphase source semi-implicit
//!    (`heat_source - heat_coeff * T^{n+1}`);
//! 2. intermediate velocity `u*` (Eqs. 16-17): implicit diagonal viscous operator, explicit TVD
//!    momentum convection, explicit viscous remainder, `alpha` and gravity;
//! 3. the velocity-pressure loop (Eqs. 19-20) with the ideal-gas density term and the drag
//!    `beta` implicit (denominator `eps rho + dt beta`), from the extrapolated pressure until the
//!    pressure change, or the contraction's a posteriori error bound, is below the scene
//!    tolerance (see [`pressure`]).
//!
//! All symmetric positive-definite systems are solved with ICCG on the 7-point stencil
//! ([`iccg`]); every solve reports a [`SolveStats`].

// Flat arrays indexed by cell and axis are the layout of this solver: index loops read best.
#![allow(clippy::needless_range_loop)]

pub mod boundary;
pub mod iccg;
pub mod layout;
pub mod params;
pub mod solver;
pub mod tvd;
pub mod unit;
pub mod vtk;

pub use hotbed_model::properties;
pub use iccg::SolveStats;
pub use solver::{energy, momentum, pressure};
pub use solver::{DemFields, GasSolver, GasState, StepStats};
pub use unit::GasUnit;

pub use hotbed_model::properties::R_GAS;

/// Why a gas step or set-up failed. Every variant names the field, cell or system involved.
#[derive(Debug, Clone, thiserror::Error)]
pub enum GasError {
    /// A coupling input is out of range or not finite.
    #[error("input `{field}` at cell (i={i}, j={j}, k={k}) (flat index {index}) = {value}: {why}")]
    Input {
        field: String,
        i: usize,
        j: usize,
        k: usize,
        index: usize,
        value: f64,
        why: String,
    },
    /// An input block has the wrong length.
    #[error("input `{field}`: {got} values given, the grid has {want} cells")]
    Length {
        field: String,
        got: usize,
        want: usize,
    },
    /// A linear solve did not reach its tolerance.
    #[error("{system} solve did not converge: {iterations} ICCG iterations, relative residual {residual:e}")]
    NotConverged {
        system: &'static str,
        iterations: usize,
        residual: f64,
    },
    /// The velocity-pressure loop did not reach the scene tolerance.
    #[error("velocity-pressure loop did not converge in {iterations} iterations (relative pressure change {change:e}, tolerance {tolerance:e})")]
    PressureLoop {
        iterations: usize,
        change: f64,
        tolerance: f64,
    },
    /// The solution went non-finite or unphysical (the step is too large for the flow).
    #[error(
        "field `{field}` became {value} at cell (i={i}, j={j}, k={k}): the fluid step is unstable"
    )]
    Unstable {
        field: &'static str,
        i: usize,
        j: usize,
        k: usize,
        value: f64,
    },
    /// The scene cannot be used by the gas solver.
    #[error("scene: {0}")]
    Scene(String),
    /// A step size that is not a positive whole multiple of the fluid step.
    #[error("step {h} s is not a whole multiple of the fluid step dt_fluid = {dt} s")]
    StepSize { h: f64, dt: f64 },
}

impl From<hotbed_model::interface::FieldError> for GasError {
    fn from(e: hotbed_model::interface::FieldError) -> GasError {
        use hotbed_model::interface::FieldError;
        match e {
            FieldError::Length { field, got, want } => GasError::Length {
                field: field.into(),
                got,
                want,
            },
            FieldError::Value {
                field,
                index,
                ijk: (i, j, k),
                value,
                why,
            } => GasError::Input {
                field: field.into(),
                i,
                j,
                k,
                index,
                value,
                why,
            },
        }
    }
}
