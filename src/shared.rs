//! The shared gas properties of connected units ([`crate::interface::SHARED`]): units that
//! declare one as a Real parameter must hold the same value.

use crate::interface::SHARED;
use crate::master::CoSimUnit;
use modeldescription::{BaseType, Causality};

/// Check that every unit declaring a [`SHARED`] Real parameter holds the same value (read with
/// fmi2GetReal, e.g. right after fmi2ExitInitializationMode); the error names the parameter,
/// both units and both values.
pub fn check_shared(units: &mut [Box<dyn CoSimUnit>]) -> Result<(), String> {
    for s in &SHARED {
        let mut first: Option<(String, f64)> = None;
        for u in units.iter_mut() {
            let Some(v) = u.description().variable_by_name(s.name) else {
                continue;
            };
            if v.base_type() != BaseType::Real || v.causality != Causality::Parameter {
                continue;
            }
            let vr = v.value_reference;
            let mut x = [0.0];
            u.get_real(&[vr], &mut x).map_err(|e| e.to_string())?;
            match &first {
                None => first = Some((u.name().to_string(), x[0])),
                Some((n, y)) if y.to_bits() != x[0].to_bits() => {
                    return Err(format!(
                        "shared gas property `{}` disagrees: {n} has {y} {}, {} has {} {}",
                        s.name,
                        s.unit,
                        u.name(),
                        x[0],
                        s.unit
                    ))
                }
                Some(_) => {}
            }
        }
    }
    Ok(())
}
