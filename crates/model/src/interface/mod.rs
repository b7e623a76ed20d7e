//! The coupling interface between the gas unit and the DEM unit, declared once: every coupling
//! field (name, unit, description, valid range, direction) in one typed table per direction
//! ([`DemToGas`], [`GasToDem`]: an enum whose order is the value-reference order of both
//! units), and the gas properties both units are parameterised with ([`SharedProperty`]).
//! Both units' variable tables (names, units, descriptions, min/max of the blocks), both
//! solvers' input checks ([`Field::check`]), the two field structs ([`DemFields`],
//! [`GasFields`], indexed by the enums) and the application's connections and analyses read
//! these; adding a field is one variant, one row and one `match` arm the compiler asks for.

mod fields;

pub use fields::{DemFields, FieldError, GasFields};

/// A bound of a valid range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    /// The value itself is allowed.
    Closed(f64),
    /// The value itself is not allowed (porosity 0, a temperature of 0 K).
    Open(f64),
}

impl Bound {
    pub const fn value(self) -> f64 {
        match self {
            Bound::Closed(x) | Bound::Open(x) => x,
        }
    }
}

/// One coupling field: a block of one value per grid cell (grid order).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Field {
    pub name: &'static str,
    /// Unit (UnitDefinitions syntax); "" for dimensionless.
    pub unit: &'static str,
    pub description: &'static str,
    /// Valid range, where there is one (FMI `min` / `max` are the bounds' values).
    pub min: Option<Bound>,
    pub max: Option<Bound>,
    pub direction: Direction,
}

impl Field {
    /// FMI `min`.
    pub fn fmi_min(&self) -> Option<f64> {
        self.min.map(Bound::value)
    }
    /// FMI `max`.
    pub fn fmi_max(&self) -> Option<f64> {
        self.max.map(Bound::value)
    }
    /// Why `x` is not a valid value of this field (not finite, or outside its range), if so.
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    pub fn check(&self, x: f64) -> Result<(), String> {
        if !x.is_finite() {
            return Err("not a finite number".into());
        }
        let low = match self.min {
            Some(Bound::Closed(m)) => x >= m,
            Some(Bound::Open(m)) => x > m,
            None => true,
        };
        let high = match self.max {
            Some(Bound::Closed(m)) => x <= m,
            Some(Bound::Open(m)) => x < m,
            None => true,
        };
        if low && high {
            Ok(())
        } else {
            Err(format!("{} must lie in {}", self.name, self.range_text()))
        }
    }
    /// The range as a mathematician writes it: `(0, 1]`, `[0, inf)`.
    pub fn range_text(&self) -> String {
        let lo = match self.min {
            Some(Bound::Closed(m)) => format!("[{m}"),
            Some(Bound::Open(m)) => format!("({m}"),
            None => "(-inf".into(),
        };
        let hi = match self.max {
            Some(Bound::Closed(m)) => format!("{m}]"),
            Some(Bound::Open(m)) => format!("{m})"),
            None => "inf)".into(),
        };
        format!("{lo}, {hi}")
    }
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
    direction: Direction,
    name: &'static str,
    unit: &'static str,
    description: &'static str,
    min: Option<Bound>,
    max: Option<Bound>,
) -> Field {
    Field {
        name,
        unit,
        description,
        min,
        max,
        direction,
    }
}

use Bound::{Closed, Open};
use Direction::{DemToGas as D2G, GasToDem as G2D};

/// The DEM's coupling outputs, the gas's inputs, in value-reference order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DemToGas {
    Porosity,
    Beta,
    AlphaX,
    AlphaY,
    AlphaZ,
    HeatSource,
    HeatCoeff,
}

/// The gas's field outputs, the DEM's inputs, in value-reference order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum GasToDem {
    UGasX,
    UGasY,
    UGasZ,
    PGas,
    TGas,
    RhoGas,
}

/// DEM -> gas: the declaration, one row per [`DemToGas`] variant in its order.
pub const DEM_TO_GAS: [Field; 7] = [
    field(
        D2G,
        "porosity",
        "",
        "gas volume fraction eps",
        Some(Open(0.0)),
        Some(Closed(1.0)),
    ),
    field(
        D2G,
        "beta",
        "kg/(m3.s)",
        "drag coefficient sum beta_a V_a/(1-eps_a) delta",
        Some(Closed(0.0)),
        None,
    ),
    field(
        D2G,
        "alpha_x",
        "N/m3",
        "drag source sum beta_a V_a/(1-eps_a) v_a,x delta",
        None,
        None,
    ),
    field(
        D2G,
        "alpha_y",
        "N/m3",
        "drag source sum beta_a V_a/(1-eps_a) v_a,y delta",
        None,
        None,
    ),
    field(
        D2G,
        "alpha_z",
        "N/m3",
        "drag source sum beta_a V_a/(1-eps_a) v_a,z delta",
        None,
        None,
    ),
    field(
        D2G,
        "heat_source",
        "W/m3",
        "interphase heat source sum h_a A_a T_a delta",
        None,
        None,
    ),
    field(
        D2G,
        "heat_coeff",
        "W/(m3.K)",
        "interphase heat coefficient sum h_a A_a delta",
        Some(Closed(0.0)),
        None,
    ),
];

/// Gas -> DEM: the declaration, one row per [`GasToDem`] variant in its order.
pub const GAS_TO_DEM: [Field; 6] = [
    field(
        G2D,
        "u_gas_x",
        "m/s",
        "interstitial gas velocity x at cell centres",
        None,
        None,
    ),
    field(
        G2D,
        "u_gas_y",
        "m/s",
        "interstitial gas velocity y at cell centres",
        None,
        None,
    ),
    field(
        G2D,
        "u_gas_z",
        "m/s",
        "interstitial gas velocity z at cell centres",
        None,
        None,
    ),
    field(
        G2D,
        "p_gas",
        "Pa",
        "gas pressure at cell centres",
        Some(Open(0.0)),
        None,
    ),
    field(
        G2D,
        "T_gas",
        "K",
        "gas temperature at cell centres",
        Some(Open(0.0)),
        None,
    ),
    field(
        G2D,
        "rho_gas",
        "kg/m3",
        "gas density at cell centres",
        Some(Open(0.0)),
        None,
    ),
];

impl DemToGas {
    pub const ALL: [DemToGas; 7] = [
        DemToGas::Porosity,
        DemToGas::Beta,
        DemToGas::AlphaX,
        DemToGas::AlphaY,
        DemToGas::AlphaZ,
        DemToGas::HeatSource,
        DemToGas::HeatCoeff,
    ];
    /// This field's row of [`DEM_TO_GAS`].
    pub const fn spec(self) -> &'static Field {
        &DEM_TO_GAS[self as usize]
    }
    pub const fn name(self) -> &'static str {
        self.spec().name
    }
    /// The variant at value-reference offset `k`.
    pub fn from_index(k: usize) -> Option<DemToGas> {
        Self::ALL.get(k).copied()
    }
    /// The variant named `name` (an FMI variable name).
    pub fn from_name(name: &str) -> Option<DemToGas> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }
}

impl GasToDem {
    pub const ALL: [GasToDem; 6] = [
        GasToDem::UGasX,
        GasToDem::UGasY,
        GasToDem::UGasZ,
        GasToDem::PGas,
        GasToDem::TGas,
        GasToDem::RhoGas,
    ];
    /// This field's row of [`GAS_TO_DEM`].
    pub const fn spec(self) -> &'static Field {
        &GAS_TO_DEM[self as usize]
    }
    pub const fn name(self) -> &'static str {
        self.spec().name
    }
    /// The variant at value-reference offset `k`.
    pub fn from_index(k: usize) -> Option<GasToDem> {
        Self::ALL.get(k).copied()
    }
    /// The variant named `name` (an FMI variable name).
    pub fn from_name(name: &str) -> Option<GasToDem> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }
    /// The velocity component along axis `a` (0 = x).
    pub const fn velocity(a: usize) -> GasToDem {
        [GasToDem::UGasX, GasToDem::UGasY, GasToDem::UGasZ][a]
    }
}

// The enums and the tables cannot drift apart: each row's direction and position are checked
// at compile time.
const _: () = {
    let mut k = 0;
    while k < DemToGas::ALL.len() {
        assert!(DemToGas::ALL[k] as usize == k);
        assert!(matches!(DEM_TO_GAS[k].direction, Direction::DemToGas));
        k += 1;
    }
    let mut k = 0;
    while k < GasToDem::ALL.len() {
        assert!(GasToDem::ALL[k] as usize == k);
        assert!(matches!(GAS_TO_DEM[k].direction, Direction::GasToDem));
        k += 1;
    }
};

/// Every field with its direction.
pub fn fields() -> impl Iterator<Item = (&'static Field, Direction)> {
    DEM_TO_GAS
        .iter()
        .chain(GAS_TO_DEM.iter())
        .map(|f| (f, f.direction))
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
        *min = f.fmi_min();
        *max = f.fmi_max();
    }
    v
}

/// A gas property both units are parameterised with (fixed parameters of the same name in
/// both; they must agree, checked by the application when it connects them). All are > 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SharedProperty {
    Viscosity,
    Conductivity,
    HeatCapacity,
}

/// One shared gas property's declaration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shared {
    pub name: &'static str,
    pub unit: &'static str,
    pub description: &'static str,
}

/// The shared gas properties, in [`SharedProperty`] order (that of both units' parameter
/// tables).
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

impl SharedProperty {
    pub const ALL: [SharedProperty; 3] = [
        SharedProperty::Viscosity,
        SharedProperty::Conductivity,
        SharedProperty::HeatCapacity,
    ];
    /// This property's row of [`SHARED`].
    pub const fn spec(self) -> &'static Shared {
        &SHARED[self as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_unique_and_the_structs_follow_the_enums() {
        let mut all: Vec<&str> = fields().map(|(f, _)| f.name).collect();
        all.extend(SHARED.iter().map(|s| s.name));
        let n = all.len();
        all.sort_unstable();
        all.dedup();
        assert_eq!(all.len(), n);
        // Each block of a struct is the one its enum variant names (distinct markers).
        let mut c = DemFields::empty(1);
        for f in DemToGas::ALL {
            c[f][0] = f as usize as f64 + 0.5;
        }
        for (k, (f, v)) in c.blocks().into_iter().enumerate() {
            assert_eq!((f as usize, v[0]), (k, k as f64 + 0.5));
        }
        let mut g = GasFields::uniform(1, [0.0; 3], 1.0, 1.0, 1.0, 1.0, 1.0, 1.0);
        for f in GasToDem::ALL {
            g[f][0] = f as usize as f64 + 0.5;
        }
        for (k, (f, v)) in g.blocks().into_iter().enumerate() {
            assert_eq!((f as usize, v[0]), (k, k as f64 + 0.5));
        }
    }

    #[test]
    fn ranges_are_checked_with_their_open_and_closed_ends() {
        let eps = DemToGas::Porosity.spec();
        assert!(eps.check(1.0).is_ok() && eps.check(1e-9).is_ok());
        assert!(eps.check(0.0).is_err() && eps.check(1.0 + 1e-15).is_err());
        assert!(eps.check(f64::NAN).is_err());
        assert_eq!(eps.range_text(), "(0, 1]");
        assert!(DemToGas::Beta.spec().check(0.0).is_ok());
        assert!(DemToGas::Beta.spec().check(-1e-300).is_err());
        assert!(GasToDem::TGas.spec().check(0.0).is_err());
        assert!(GasToDem::UGasX.spec().check(-1e30).is_ok());
        assert!(GasToDem::UGasX.spec().check(f64::INFINITY).is_err());
    }
}
