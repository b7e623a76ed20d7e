//! The variable table: one list that generates `modelDescription.xml` *and* the value references
//! the unit code uses, so the two cannot drift.

use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Causality {
    Parameter,
    CalculatedParameter,
    Input,
    Output,
    Local,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Variability {
    Constant,
    Fixed,
    Tunable,
    Discrete,
    Continuous,
}

/// Type and start value of a variable (the start applies to every element of a block).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum VarType {
    Real {
        start: Option<f64>,
        /// Unit, e.g. "m/s" (declared in UnitDefinitions).
        unit: Option<String>,
        min: Option<f64>,
        max: Option<f64>,
        nominal: Option<f64>,
    },
    Integer {
        start: Option<i32>,
    },
    Boolean {
        start: Option<bool>,
    },
    String {
        start: Option<String>,
    },
}

/// One scalar variable (`len == 1`) or one field block of `len` consecutive value references.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct VarSpec {
    /// Base name, e.g. "porosity"; block elements are named by the shell's naming convention.
    pub name: String,
    pub description: String,
    pub causality: Causality,
    pub variability: Variability,
    pub ty: VarType,
    pub len: usize,
}

impl VarSpec {
    /// A Real scalar or block with a start value and unit.
    pub fn real(
        name: &str,
        description: &str,
        causality: Causality,
        variability: Variability,
        start: Option<f64>,
        unit: &str,
        len: usize,
    ) -> VarSpec {
        VarSpec {
            name: name.into(),
            description: description.into(),
            causality,
            variability,
            ty: VarType::Real {
                start,
                unit: (!unit.is_empty()).then(|| unit.to_string()),
                min: None,
                max: None,
                nominal: None,
            },
            len,
        }
    }
}

/// The table of a unit's variables, in declaration order.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VarTable {
    pub vars: Vec<VarSpec>,
}
