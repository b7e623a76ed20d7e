//! Coupling schemes: how one macro step `[t, t + h]` of a coupled [`System`] is taken. Each
//! scheme is one small type behind [`Scheme`] in its own file, so a new one is one new file and
//! one line in the application's name table (`hotbed::schemes`). The iterative scheme's update
//! of the interface values is, in the same way, one type behind [`update::Update`] per rule.

mod gauss_seidel;
mod iterative;
mod jacobi;
pub mod update;

pub use gauss_seidel::GaussSeidel;
pub use iterative::Iterative;
pub use jacobi::Jacobi;
pub use update::{iqn_ils, Aitken, Constant, IqnIls, Update};

use super::coupling::System;
use super::unit::CoSimUnit;
use super::MasterError;

/// What a scheme reports for one macro step.
#[derive(Clone, Debug, Default)]
pub struct StepReport {
    /// Coupling iterations used (1 for explicit schemes).
    pub iterations: usize,
    /// Final scaled residual of the interface values (0 for explicit schemes).
    pub residual: f64,
}

/// A coupling scheme: how one macro step `[t, t + h]` is taken.
pub trait Scheme: Send {
    fn name(&self) -> String;
    /// Check that the scheme can drive these units and tell them how it will step them (before
    /// the first [`Scheme::advance`]; a scheme that needs it also calls it from there). The
    /// default: the units are never rolled back (noSetFMUStatePriorToCurrentPoint = true).
    fn prepare(&mut self, sys: &mut System) -> Result<(), MasterError> {
        for u in sys.units.iter_mut() {
            u.set_may_roll_back(false);
        }
        Ok(())
    }
    fn advance(&mut self, sys: &mut System, t: f64, h: f64) -> Result<StepReport, MasterError>;
}

/// Step one unit, naming it in the error.
fn step(units: &mut [Box<dyn CoSimUnit>], u: usize, t: f64, h: f64) -> Result<(), MasterError> {
    units[u].do_step(t, h).map_err(|e| MasterError::Unit {
        unit: units[u].name().to_string(),
        time: t,
        source: Box::new(e),
    })
}
