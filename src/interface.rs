//! The coupling interface between the gas unit and the DEM unit, declared once: every coupling
//! field (name, unit, description, valid range, direction) and every gas property both units
//! need. Both units' variable tables (names, units, descriptions, min/max of the blocks; the
//! DEM's and the gas's coupling value references follow this order) are built from these lists,
//! connections are made by these names (`Connections::by_name`, the SSP export), and
//! [`check_shared`] checks at initialisation that connected units agree on the shared
//! properties. Adding a field is one line here plus its place in the two solvers' field structs
//! ([`crate::gas::Coupling`] / [`crate::dem::GasFields`], whose `fields()` follow these orders).

use crate::master::unit::CoSimUnit;
use modeldescription::{BaseType, Causality};

/// One coupling field: a block of one value per grid cell (grid order).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Field {
    pub name: &'static str,
    /// Unit (UnitDefinitions syntax); "" for dimensionless.
    pub unit: &'static str,
    pub description: &'static str,
    /// Valid range (FMI `min` / `max`), where there is one.
    pub min: Option<f64>,
    pub max: Option<f64>,
}

/// Which unit produces a field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// DEM output, gas input.
    DemToGas,
    /// Gas output, DEM input.
    GasToDem,
}

const fn field(
    name: &'static str,
    unit: &'static str,
    description: &'static str,
    min: Option<f64>,
    max: Option<f64>,
) -> Field {
    Field {
        name,
        unit,
        description,
        min,
        max,
    }
}

/// DEM -> gas, in value-reference order (the gas's inputs, the DEM's coupling outputs).
pub const DEM_TO_GAS: [Field; 7] = [
    field(
        "porosity",
        "",
        "gas volume fraction eps",
        Some(0.0),
        Some(1.0),
    ),
    field(
        "beta",
        "kg/(m3.s)",
        "drag coefficient sum beta_a V_a/(1-eps_a) delta",
        Some(0.0),
        None,
    ),
    field(
        "alpha_x",
        "N/m3",
        "drag source sum beta_a V_a/(1-eps_a) v_a,x delta",
        None,
        None,
    ),
    field(
        "alpha_y",
        "N/m3",
        "drag source sum beta_a V_a/(1-eps_a) v_a,y delta",
        None,
        None,
    ),
    field(
        "alpha_z",
        "N/m3",
        "drag source sum beta_a V_a/(1-eps_a) v_a,z delta",
        None,
        None,
    ),
    field(
        "heat_source",
        "W/m3",
        "interphase heat source sum h_a A_a T_a delta",
        None,
        None,
    ),
    field(
        "heat_coeff",
        "W/(m3.K)",
        "interphase heat coefficient sum h_a A_a delta",
        Some(0.0),
        None,
    ),
];

/// Gas -> DEM, in value-reference order (the gas's field outputs, the DEM's inputs).
pub const GAS_TO_DEM: [Field; 6] = [
    field(
        "u_gas_x",
        "m/s",
        "interstitial gas velocity x at cell centres",
        None,
        None,
    ),
    field(
        "u_gas_y",
        "m/s",
        "interstitial gas velocity y at cell centres",
        None,
        None,
    ),
    field(
        "u_gas_z",
        "m/s",
        "interstitial gas velocity z at cell centres",
        None,
        None,
    ),
    field(
        "p_gas",
        "Pa",
        "gas pressure at cell centres",
        Some(0.0),
        None,
    ),
    field(
        "T_gas",
        "K",
        "gas temperature at cell centres",
        Some(0.0),
        None,
    ),
    field(
        "rho_gas",
        "kg/m3",
        "gas density at cell centres",
        Some(0.0),
        None,
    ),
];

/// Every field with its direction.
pub fn fields() -> impl Iterator<Item = (&'static Field, Direction)> {
    DEM_TO_GAS
        .iter()
        .map(|f| (f, Direction::DemToGas))
        .chain(GAS_TO_DEM.iter().map(|f| (f, Direction::GasToDem)))
}

/// Names of `list`, in order.
pub const fn names<const N: usize>(list: &[Field; N]) -> [&'static str; N] {
    let mut out = [""; N];
    let mut k = 0;
    while k < N {
        out[k] = list[k].name;
        k += 1;
    }
    out
}

/// Start values of a field block in a unit's table.
#[derive(Clone, Debug, PartialEq)]
pub enum Start {
    /// None (an output, `initial="calculated"`).
    None,
    /// The same value in every cell.
    Uniform(f64),
    /// One value per cell.
    PerCell(Vec<f64>),
}

/// The block variable of field `f` on `cells` cells for a unit's variable table: name, unit,
/// description and min / max as declared; continuous; `start` as given.
pub fn var_spec(
    f: &Field,
    causality: fmi2_shell::Causality,
    start: Start,
    cells: usize,
) -> fmi2_shell::VarSpec {
    use fmi2_shell::{VarSpec, VarType, Variability::Continuous};
    let mut v = match start {
        Start::PerCell(s) => {
            VarSpec::real_block(f.name, f.description, causality, Continuous, s, f.unit)
        }
        Start::Uniform(x) => VarSpec::real(
            f.name,
            f.description,
            causality,
            Continuous,
            Some(x),
            f.unit,
            cells,
        ),
        Start::None => VarSpec::real(
            f.name,
            f.description,
            causality,
            Continuous,
            None,
            f.unit,
            cells,
        ),
    };
    if let VarType::Real { min, max, .. } = &mut v.ty {
        *min = f.min;
        *max = f.max;
    }
    v
}

/// A gas property both units are parameterised with (fixed parameters of the same name in
/// both; they must agree, [`check_shared`]). All are > 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shared {
    pub name: &'static str,
    pub unit: &'static str,
    pub description: &'static str,
}

/// The shared gas properties, in the order of both units' parameter tables.
pub const SHARED: [Shared; 3] = [
    Shared {
        name: "gas_viscosity",
        unit: "Pa.s",
        description: "gas dynamic viscosity mu",
    },
    Shared {
        name: "gas_conductivity",
        unit: "W/(m.K)",
        description: "gas thermal conductivity k_f",
    },
    Shared {
        name: "gas_cp",
        unit: "J/(kg.K)",
        description: "gas heat capacity Cp",
    },
];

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_the_solver_structs_follow_the_order() {
        let mut all: Vec<&str> = fields().map(|(f, _)| f.name).collect();
        all.extend(SHARED.iter().map(|s| s.name));
        let n = all.len();
        all.sort_unstable();
        all.dedup();
        assert_eq!(all.len(), n);
        let c = crate::gas::Coupling::empty(3);
        let got: Vec<&str> = c.fields().iter().map(|(n, _)| *n).collect();
        assert_eq!(got, names(&DEM_TO_GAS));
        let g = crate::dem::GasFields::uniform(3, [0.0; 3], 1.0, 1.0, 1.0, 1.0, 1.0, 1.0);
        let got: Vec<&str> = g.fields().iter().map(|(n, _)| *n).collect();
        assert_eq!(got, names(&GAS_TO_DEM));
    }
}
