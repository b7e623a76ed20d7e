//! The coupling schemes by the names scenes, system files and the CLI give them: the one table
//! from a name and a scene's `[coupling]` options to a [`fmi2_master::Scheme`]. A new scheme is
//! its file in the master and one arm here.

use crate::master::schemes::{
    Aitken, Constant, GaussSeidel, IqnIls, Iterative, Jacobi, Scheme, Update,
};
use crate::master::{CoSimUnit, MasterError};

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
            let update: Box<dyn Update> = match c.relaxation.as_str() {
                "constant" => Box::new(Constant::new(c.omega)),
                "aitken" => Box::new(Aitken::new(c.omega)),
                "iqn_ils" => Box::new(IqnIls::new(c.omega, c.reuse)),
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
            Box::new(Iterative::new(update, c.tolerance, c.max_iterations))
        }
        other => {
            return Err(MasterError::Connection(format!(
                "unknown coupling scheme `{other}`: use jacobi, gauss_seidel (units in order), gauss_seidel_dem_first, gauss_seidel_gas_first or iterative"
            )))
        }
    })
}
