//! Coupling schemes: how one macro step `[t, t + h]` of a coupled [`System`] is taken. Each
//! scheme is one small type behind [`Scheme`] in its own file, so a new one (IQN-ILS, say) is
//! one new file and one line in [`scheme_from_name`].

mod gauss_seidel;
pub mod iqn_ils;
mod iterative;
mod jacobi;

pub use gauss_seidel::GaussSeidel;
pub use iterative::{Iterative, Relaxation};
pub use jacobi::Jacobi;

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

/// Build a scheme from its name (CLI flag or scene).
pub fn scheme_from_name(
    name: &str,
    units: &[Box<dyn CoSimUnit>],
    c: &crate::scene::Coupling,
) -> Result<Box<dyn Scheme>, MasterError> {
    let index = |n: &str| {
        units.iter().position(|u| u.name() == n).ok_or_else(|| {
            MasterError::Connection(format!("scheme `{name}` needs a unit named `{n}`"))
        })
    };
    Ok(match name {
        "jacobi" => Box::new(Jacobi::new(c.extrapolate)),
        // Any units, in the order given.
        "gauss_seidel" => Box::new(GaussSeidel::new(
            (0..units.len()).collect(),
            "in_order",
            c.extrapolate,
        )),
        "gauss_seidel_dem_first" => {
            Box::new(GaussSeidel::new(vec![index("dem")?, index("gas")?], "dem_first", c.extrapolate))
        }
        "gauss_seidel_gas_first" => {
            Box::new(GaussSeidel::new(vec![index("gas")?, index("dem")?], "gas_first", c.extrapolate))
        }
        "iterative" => {
            let relax = match c.relaxation.as_str() {
                "constant" => Relaxation::Constant(c.omega),
                "aitken" => Relaxation::Aitken(c.omega),
                "iqn_ils" => Relaxation::IqnIls {
                    omega: c.omega,
                    reuse: c.reuse,
                },
                other => {
                    return Err(MasterError::Connection(format!(
                        "coupling.relaxation = \"{other}\": use \"constant\", \"aitken\" or \"iqn_ils\""
                    )))
                }
            };
            if c.tolerance.is_nan() || c.tolerance < 0.0 {
                return Err(MasterError::Connection(format!(
                    "coupling.tolerance = {}: must be >= 0",
                    c.tolerance
                )));
            }
            if c.max_iterations == 0 {
                return Err(MasterError::Connection(
                    "coupling.max_iterations = 0: must be >= 1".into(),
                ));
            }
            if !(c.omega > 0.0 && c.omega <= 1.0) {
                return Err(MasterError::Connection(format!(
                    "coupling.omega = {}: must be in (0, 1]",
                    c.omega
                )));
            }
            Box::new(Iterative::new(relax, c.tolerance, c.max_iterations))
        }
        other => {
            return Err(MasterError::Connection(format!(
                "unknown coupling scheme `{other}`: use jacobi, gauss_seidel (units in order), gauss_seidel_dem_first, gauss_seidel_gas_first or iterative"
            )))
        }
    })
}
