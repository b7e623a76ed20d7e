//! The two field structs the units exchange, indexed by the interface's enums: what the DEM
//! maps to the grid ([`DemFields`]) and what the gas gives the particles ([`GasFields`]).
//! The solvers read the blocks by their physical names (`porosity`, `beta`, `u[a]`); the units,
//! the master side and the checks go through the enums, so no name or order is written twice.

use super::{DemToGas, Field, GasToDem};
use crate::grid::Grid;
use crate::properties::{GasProperties, PropertyLaw};
use serde::{Deserialize, Serialize};
use std::ops::{Index, IndexMut};

/// A coupling input that is the wrong length or outside its field's range.
#[derive(Clone, Debug, PartialEq)]
pub enum FieldError {
    /// A block has the wrong length.
    Length {
        field: &'static str,
        got: usize,
        want: usize,
    },
    /// A value is not finite or outside [`Field::check`]'s range.
    Value {
        field: &'static str,
        index: usize,
        ijk: (usize, usize, usize),
        value: f64,
        why: String,
    },
}

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FieldError::Length { field, got, want } => {
                write!(f, "input {field}: {got} values for {want} cells")
            }
            FieldError::Value {
                field,
                index,
                ijk: (i, j, k),
                value,
                why,
            } => write!(
                f,
                "input {field}[{index}] (cell i={i}, j={j}, k={k}) = {value}: {why}"
            ),
        }
    }
}

/// Lengths and ranges of `blocks` on `grid`; the first problem names the field and the cell.
fn check_blocks<'a>(
    blocks: impl IntoIterator<Item = (&'static Field, &'a Vec<f64>)>,
    grid: &Grid,
) -> Result<(), FieldError> {
    let n = grid.cells();
    for (f, v) in blocks {
        if v.len() != n {
            return Err(FieldError::Length {
                field: f.name,
                got: v.len(),
                want: n,
            });
        }
        for (c, &x) in v.iter().enumerate() {
            if let Err(why) = f.check(x) {
                return Err(FieldError::Value {
                    field: f.name,
                    index: c,
                    ijk: grid.ijk(c),
                    value: x,
                    why,
                });
            }
        }
    }
    Ok(())
}

/// The DEM's fields on the grid, the gas unit's coupling inputs: one value per interior cell
/// in grid order, one block per [`DemToGas`] variant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemFields {
    /// Porosity eps \[-\], in (0, 1].
    pub porosity: Vec<f64>,
    /// Drag coefficient beta \[kg/(m3 s)\], >= 0.
    pub beta: Vec<f64>,
    /// alpha = sum beta V/(1-eps) v delta \[N/m3\] (x, y, z).
    pub alpha: [Vec<f64>; 3],
    /// Interphase heat source sum h A T_a delta \[W/m3\].
    pub heat_source: Vec<f64>,
    /// Interphase heat coefficient sum h A delta \[W/(m3 K)\], >= 0.
    pub heat_coeff: Vec<f64>,
}

impl DemFields {
    /// No particles: porosity 1, no drag, no heat exchange.
    pub fn empty(cells: usize) -> DemFields {
        let z = || vec![0.0; cells];
        DemFields {
            porosity: vec![1.0; cells],
            beta: z(),
            alpha: [z(), z(), z()],
            heat_source: z(),
            heat_coeff: z(),
        }
    }
    /// The blocks in [`DemToGas`] order.
    pub fn blocks(&self) -> [(DemToGas, &Vec<f64>); 7] {
        DemToGas::ALL.map(|f| (f, &self[f]))
    }
    /// Build from one block per field in [`DemToGas`] order (e.g. shipped start values).
    pub fn from_blocks(mut b: [Vec<f64>; 7]) -> DemFields {
        let mut out = DemFields::empty(0);
        for f in DemToGas::ALL {
            out[f] = std::mem::take(&mut b[f as usize]);
        }
        out
    }
    /// Lengths and ranges ([`Field::check`]); the error names the field and the cell.
    pub fn validate(&self, grid: &Grid) -> Result<(), FieldError> {
        check_blocks(self.blocks().map(|(f, v)| (f.spec(), v)), grid)
    }
}

impl Index<DemToGas> for DemFields {
    type Output = Vec<f64>;
    fn index(&self, f: DemToGas) -> &Vec<f64> {
        match f {
            DemToGas::Porosity => &self.porosity,
            DemToGas::Beta => &self.beta,
            DemToGas::AlphaX => &self.alpha[0],
            DemToGas::AlphaY => &self.alpha[1],
            DemToGas::AlphaZ => &self.alpha[2],
            DemToGas::HeatSource => &self.heat_source,
            DemToGas::HeatCoeff => &self.heat_coeff,
        }
    }
}

impl IndexMut<DemToGas> for DemFields {
    fn index_mut(&mut self, f: DemToGas) -> &mut Vec<f64> {
        match f {
            DemToGas::Porosity => &mut self.porosity,
            DemToGas::Beta => &mut self.beta,
            DemToGas::AlphaX => &mut self.alpha[0],
            DemToGas::AlphaY => &mut self.alpha[1],
            DemToGas::AlphaZ => &mut self.alpha[2],
            DemToGas::HeatSource => &mut self.heat_source,
            DemToGas::HeatCoeff => &mut self.heat_coeff,
        }
    }
}

/// Gas fields at the cell centres (the DEM unit's inputs), grid order, one block per
/// [`GasToDem`] variant, with the gas properties the particles' drag and heat need.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GasFields {
    /// Interstitial gas velocity \[m/s\] per axis.
    pub u: [Vec<f64>; 3],
    /// Pressure \[Pa\].
    pub p: Vec<f64>,
    /// Temperature \[K\].
    pub t: Vec<f64>,
    /// Density \[kg/m3\].
    pub rho: Vec<f64>,
    /// Viscosity \[Pa s\], conductivity \[W/(m K)\], heat capacity \[J/(kg K)\] (uniform;
    /// mu and k_f at `t_ref` when `properties` makes them follow the temperature).
    pub mu: f64,
    pub k_f: f64,
    pub cp: f64,
    /// How mu and k_f follow the gas temperature (`gas.properties`), through (`t_ref`, `mu`)
    /// and (`t_ref`, `k_f`). Not part of the serialized state (whose layout stays that of
    /// earlier versions): the DEM unit sets both from its scene, also when it restores a state.
    #[serde(skip)]
    pub properties: PropertyLaw,
    /// The reference temperature of `properties` \[K\].
    #[serde(skip)]
    pub t_ref: f64,
}

impl GasFields {
    /// Uniform fields on `cells` cells.
    #[allow(clippy::too_many_arguments)]
    pub fn uniform(
        cells: usize,
        u: [f64; 3],
        p: f64,
        t: f64,
        rho: f64,
        mu: f64,
        k_f: f64,
        cp: f64,
    ) -> GasFields {
        GasFields {
            u: std::array::from_fn(|a| vec![u[a]; cells]),
            p: vec![p; cells],
            t: vec![t; cells],
            rho: vec![rho; cells],
            mu,
            k_f,
            cp,
            properties: PropertyLaw::Constant,
            t_ref: t,
        }
    }

    /// These fields with mu and k_f following `law` from their values at `t_ref`.
    pub fn with_properties(mut self, law: PropertyLaw, t_ref: f64) -> GasFields {
        self.properties = law;
        self.t_ref = t_ref;
        self
    }

    /// mu(T) and k_f(T) of this gas.
    pub fn gas_properties(&self) -> GasProperties {
        self.properties.anchored(self.mu, self.k_f, self.t_ref)
    }

    /// The blocks in [`GasToDem`] order.
    pub fn blocks(&self) -> [(GasToDem, &Vec<f64>); 6] {
        GasToDem::ALL.map(|f| (f, &self[f]))
    }

    /// Lengths and ranges ([`Field::check`]); the error names the field and the cell.
    pub fn validate(&self, grid: &Grid) -> Result<(), FieldError> {
        check_blocks(self.blocks().map(|(f, v)| (f.spec(), v)), grid)
    }
}

impl Index<GasToDem> for GasFields {
    type Output = Vec<f64>;
    fn index(&self, f: GasToDem) -> &Vec<f64> {
        match f {
            GasToDem::UGasX => &self.u[0],
            GasToDem::UGasY => &self.u[1],
            GasToDem::UGasZ => &self.u[2],
            GasToDem::PGas => &self.p,
            GasToDem::TGas => &self.t,
            GasToDem::RhoGas => &self.rho,
        }
    }
}

impl IndexMut<GasToDem> for GasFields {
    fn index_mut(&mut self, f: GasToDem) -> &mut Vec<f64> {
        match f {
            GasToDem::UGasX => &mut self.u[0],
            GasToDem::UGasY => &mut self.u[1],
            GasToDem::UGasZ => &mut self.u[2],
            GasToDem::PGas => &mut self.p,
            GasToDem::TGas => &mut self.t,
            GasToDem::RhoGas => &mut self.rho,
        }
    }
}
