//! `modelDescription.xml` from a [`VarTable`], on the `modeldescription` crate's types.
//!
//! Rules applied (FMI 2.0, section 2.2.7 "initial" table):
//! - parameter (fixed/tunable): `initial="exact"`, start written;
//! - calculatedParameter: `initial="calculated"`, no start;
//! - input: no `initial`, start written;
//! - output/local: `initial="exact"` with a start value (or when constant), else
//!   `initial="calculated"` without start.
//!
//! ModelStructure: every output element in `Outputs`, and every output/calculated parameter
//! with `initial="calculated"` in `InitialUnknowns`, all with `dependencies=""` (our outputs
//! have no direct feedthrough: they are functions of the state at the communication point).

use crate::log::CATEGORIES;
use crate::vars::{Causality, NamingConvention, VarTable, VarType, Variability};
use modeldescription as md;

pub use md::DefaultExperiment as Experiment;

/// What a model description needs besides the variable table.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModelInfo {
    /// `modelName`.
    pub model_name: String,
    /// `modelIdentifier` (the shared library's file stem).
    pub model_identifier: String,
    /// `guid` (from [`crate::Unit::guid`]).
    pub guid: String,
    /// `description`.
    pub description: String,
    /// `DefaultExperiment` (start, stop, tolerance, step size).
    pub experiment: Option<Experiment>,
    /// How block elements are named.
    pub naming: NamingConvention,
}

/// SI decomposition of a unit string such as `"kg/(m3 s)"`, `"W/(m3 K)"`, `"m/s2"`, `"Pa"`
/// (factors separated by spaces, `*` or `.`, integer exponents, at most one `/`);
/// `None` when a symbol is not known (the Unit is then declared without BaseUnit).
pub fn base_unit(unit: &str) -> Option<md::BaseUnit> {
    // (symbol, [kg, m, s, K, mol, rad], factor)
    const SYMBOLS: [(&str, [i32; 6], f64); 16] = [
        ("kg", [1, 0, 0, 0, 0, 0], 1.0),
        ("g", [1, 0, 0, 0, 0, 0], 1e-3),
        ("m", [0, 1, 0, 0, 0, 0], 1.0),
        ("mm", [0, 1, 0, 0, 0, 0], 1e-3),
        ("um", [0, 1, 0, 0, 0, 0], 1e-6),
        ("s", [0, 0, 1, 0, 0, 0], 1.0),
        ("K", [0, 0, 0, 1, 0, 0], 1.0),
        ("mol", [0, 0, 0, 0, 1, 0], 1.0),
        ("rad", [0, 0, 0, 0, 0, 1], 1.0),
        ("N", [1, 1, -2, 0, 0, 0], 1.0),
        ("Pa", [1, -1, -2, 0, 0, 0], 1.0),
        ("J", [1, 2, -2, 0, 0, 0], 1.0),
        ("W", [1, 2, -3, 0, 0, 0], 1.0),
        ("Hz", [0, 0, -1, 0, 0, 0], 1.0),
        ("1", [0, 0, 0, 0, 0, 0], 1.0),
        ("-", [0, 0, 0, 0, 0, 0], 1.0),
    ];
    let mut exp = [0i32; 6];
    let mut factor = 1.0;
    let mut sign = 1;
    let mut depth = 0;
    let mut sign_at_open = 1;
    let s = unit.replace(['*', '.'], " ");
    let mut chars = s.chars().peekable();
    while let Some(&ch) = chars.peek() {
        match ch {
            ' ' => {
                chars.next();
            }
            '/' => {
                chars.next();
                // One '/' at the top level; everything after it is the denominator
                // (the engineering reading of "W/m2 K").
                if depth > 0 || sign == -1 {
                    return None;
                }
                sign = -1;
            }
            '(' => {
                chars.next();
                depth += 1;
                sign_at_open = sign;
            }
            ')' => {
                chars.next();
                depth -= 1;
                if depth < 0 {
                    return None;
                }
                sign = sign_at_open;
            }
            _ => {
                let mut sym = String::new();
                while let Some(&c) = chars.peek() {
                    if c.is_alphabetic() || (sym.is_empty() && matches!(c, '1' | '-')) {
                        sym.push(c);
                        chars.next();
                        if sym == "1" || sym == "-" {
                            break;
                        }
                    } else {
                        break;
                    }
                }
                let mut num = String::new();
                if chars.peek() == Some(&'^') {
                    chars.next();
                }
                while let Some(&c) = chars.peek() {
                    if c.is_ascii_digit() || (num.is_empty() && c == '-') {
                        num.push(c);
                        chars.next();
                    } else {
                        break;
                    }
                }
                let p: i32 = if num.is_empty() { 1 } else { num.parse().ok()? };
                let (_, e, f) = SYMBOLS.iter().find(|(n, _, _)| *n == sym)?;
                for (a, b) in exp.iter_mut().zip(e) {
                    *a += sign * p * b;
                }
                factor *= f.powi(sign * p);
            }
        }
    }
    if depth != 0 {
        return None;
    }
    Some(md::BaseUnit {
        kg: exp[0],
        m: exp[1],
        s: exp[2],
        k: exp[3],
        mol: exp[4],
        rad: exp[5],
        factor,
        ..md::BaseUnit::default()
    })
}

fn causality(c: Causality) -> md::Causality {
    match c {
        Causality::Parameter => md::Causality::Parameter,
        Causality::CalculatedParameter => md::Causality::CalculatedParameter,
        Causality::Input => md::Causality::Input,
        Causality::Output => md::Causality::Output,
        Causality::Local => md::Causality::Local,
    }
}

fn variability(v: Variability) -> md::Variability {
    match v {
        Variability::Constant => md::Variability::Constant,
        Variability::Fixed => md::Variability::Fixed,
        Variability::Tunable => md::Variability::Tunable,
        Variability::Discrete => md::Variability::Discrete,
        Variability::Continuous => md::Variability::Continuous,
    }
}

impl VarTable {
    /// The model description of this table, with the shell's capabilities, the 10 standard
    /// log categories, UnitDefinitions for every unit used, and [`NamingConvention::DEFAULT`].
    pub fn model_description(
        &self,
        model_name: &str,
        model_identifier: &str,
        guid: &str,
        description: &str,
        experiment: Option<Experiment>,
    ) -> md::ModelDescription {
        self.model_description_with(&ModelInfo {
            model_name: model_name.into(),
            model_identifier: model_identifier.into(),
            guid: guid.into(),
            description: description.into(),
            experiment,
            naming: NamingConvention::DEFAULT,
        })
    }

    /// [`VarTable::model_description`] with every choice in `info`.
    pub fn model_description_with(&self, info: &ModelInfo) -> md::ModelDescription {
        let mut d = md::ModelDescription::new(&info.model_name, &info.guid);
        d.description = (!info.description.is_empty()).then(|| info.description.clone());
        d.generation_tool = Some(format!("hotbed fmi2-shell {}", env!("CARGO_PKG_VERSION")));
        d.variable_naming_convention = match info.naming {
            NamingConvention::Flat => md::VariableNamingConvention::Flat,
            NamingConvention::Structured => md::VariableNamingConvention::Structured,
        };
        d.co_simulation = Some(md::CoSimulation {
            model_identifier: info.model_identifier.clone(),
            can_handle_variable_communication_step_size: true,
            can_get_and_set_fmu_state: true,
            can_serialize_fmu_state: true,
            can_be_instantiated_only_once_per_process: false,
            ..md::CoSimulation::default()
        });
        d.log_categories = CATEGORIES
            .iter()
            .map(|(n, desc)| md::Category {
                name: n.to_string(),
                description: Some(desc.to_string()),
            })
            .collect();
        d.default_experiment = info.experiment.clone();

        let mut units: Vec<String> = Vec::new();
        let total: usize = self.vars.iter().map(|v| v.len).sum();
        d.model_variables.reserve(total);
        let vr = self.vr_map();
        for (i, v) in self.vars.iter().enumerate() {
            let first = self.value_reference_in(&vr, i);
            let has_start = v.ty.has_start();
            let initial = match v.causality {
                Causality::Parameter => Some(md::Initial::Exact),
                Causality::CalculatedParameter => Some(md::Initial::Calculated),
                Causality::Input => None,
                Causality::Output | Causality::Local => {
                    if has_start || v.variability == Variability::Constant {
                        Some(md::Initial::Exact)
                    } else {
                        Some(md::Initial::Calculated)
                    }
                }
            };
            let write_start = initial != Some(md::Initial::Calculated);
            let kind = match &v.ty {
                VarType::Real {
                    start,
                    starts: _,
                    unit,
                    min,
                    max,
                    nominal,
                } => {
                    if let Some(u) = unit {
                        if !units.contains(u) {
                            units.push(u.clone());
                        }
                    }
                    md::VariableKind::Real(md::RealAttributes {
                        unit: unit.clone(),
                        min: *min,
                        max: *max,
                        nominal: *nominal,
                        start: start.filter(|_| write_start),
                        ..md::RealAttributes::default()
                    })
                }
                VarType::Integer { start } => md::VariableKind::Integer(md::IntegerAttributes {
                    start: start.filter(|_| write_start),
                    ..md::IntegerAttributes::default()
                }),
                VarType::Boolean { start } => md::VariableKind::Boolean(md::BooleanAttributes {
                    start: start.filter(|_| write_start),
                    ..md::BooleanAttributes::default()
                }),
                VarType::String { start } => md::VariableKind::String(md::StringAttributes {
                    start: start.clone().filter(|_| write_start),
                    ..md::StringAttributes::default()
                }),
            };
            let description = (!v.description.is_empty()).then(|| v.description.clone());
            for k in 0..v.len {
                let index = d.model_variables.len() as u32 + 1;
                let mut kind = kind.clone();
                if let (md::VariableKind::Real(r), true) = (&mut kind, write_start) {
                    r.start = v.real_start(k);
                }
                d.model_variables.push(md::ScalarVariable {
                    name: info.naming.element_name(&v.name, v.len, k),
                    value_reference: first + k as u32,
                    description: description.clone(),
                    causality: causality(v.causality),
                    variability: variability(v.variability),
                    initial,
                    can_handle_multiple_set_per_time_instant: None,
                    kind,
                    annotations: Vec::new(),
                });
                if v.causality == Causality::Output {
                    d.model_structure
                        .outputs
                        .push(md::Unknown::new(index, Some(Vec::new())));
                }
                if matches!(
                    v.causality,
                    Causality::Output | Causality::CalculatedParameter
                ) && initial == Some(md::Initial::Calculated)
                {
                    d.model_structure
                        .initial_unknowns
                        .push(md::Unknown::new(index, Some(Vec::new())));
                }
            }
        }
        d.unit_definitions = units
            .into_iter()
            .map(|name| md::Unit {
                base_unit: base_unit(&name),
                name,
                display_units: Vec::new(),
            })
            .collect();
        d
    }

    fn value_reference_in(&self, vr: &crate::vars::VrMap, var: usize) -> u32 {
        let base = self.vars[var].ty.base();
        vr.blocks(base)
            .iter()
            .find(|b| b.var == var)
            .map_or(0, |b| b.first)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn si_decomposition() {
        let b = base_unit("kg/(m3 s)").unwrap();
        assert_eq!((b.kg, b.m, b.s, b.k), (1, -3, -1, 0));
        let b = base_unit("W/(m3 K)").unwrap();
        assert_eq!((b.kg, b.m, b.s, b.k), (1, -1, -3, -1));
        let b = base_unit("m/s2").unwrap();
        assert_eq!((b.m, b.s), (1, -2));
        let b = base_unit("J/kg K").unwrap(); // read as J/(kg K)
        assert_eq!((b.kg, b.m, b.s, b.k), (0, 2, -2, -1));
        assert!(base_unit("m/s/s").is_none());
        let b = base_unit("mm").unwrap();
        assert_eq!((b.m, b.factor), (1, 1e-3));
        assert!(base_unit("furlong").is_none());
        assert!(base_unit("kg/(m3").is_none());
    }
}
