//! The `[parameters]` of a system set on its units before initialisation: Real, Integer,
//! Enumeration (by value or item name), Boolean and String, within the declared range.

use crate::master::coupling::System;
use crate::master::unit::CoSimUnit;
use crate::system::split;
use crate::system::SystemFile;
use crate::units::quote;
use modeldescription::{BaseType, Causality};

/// Set every `[parameters]` entry of `spec` on its unit; an error names the file, the key and
/// the value.
pub(super) fn set_all(spec: &SystemFile, sys: &mut System, file: &str) -> Result<(), String> {
    for (key, value) in &spec.parameters {
        let (un, vn) = split(file, "parameters", key)?;
        let u = sys
            .units
            .iter_mut()
            .find(|u| u.name() == un)
            .ok_or_else(|| format!("{file}: parameters.\"{key}\": no unit named `{un}`"))?;
        set_parameter(u.as_mut(), vn, value).map_err(|e| {
            format!(
                "{file}: parameters.\"{}\" = {}: {e}",
                quote(key),
                quote(&value.to_string())
            )
        })?;
    }
    Ok(())
}

fn set_parameter(u: &mut dyn CoSimUnit, name: &str, value: &toml::Value) -> Result<(), String> {
    let md = u.description().clone();
    let v = md
        .variable_by_name(name)
        .ok_or_else(|| "no variable of that name".to_string())?;
    // FMI 2.0 §2.2.7: before initialisation only parameters and inputs are the master's to
    // set; an output, a calculated parameter, a local or a constant is the unit's.
    if !matches!(v.causality, Causality::Parameter | Causality::Input)
        || v.variability == modeldescription::Variability::Constant
    {
        return Err(format!(
            "`{}` is {:?} (causality {:?}): only parameters and inputs are set",
            quote(name),
            v.variability,
            v.causality
        ));
    }
    // The model description's declared range.
    let (lo, hi) = match &v.kind {
        modeldescription::VariableKind::Real(a) => (a.min, a.max),
        modeldescription::VariableKind::Integer(a) => (a.min.map(f64::from), a.max.map(f64::from)),
        _ => (None, None),
    };
    let x = match value {
        toml::Value::Float(x) => Some(*x),
        toml::Value::Integer(x) => Some(*x as f64),
        _ => None,
    };
    if let Some(x) = x {
        if !x.is_finite() {
            return Err("must be a finite number".into());
        }
        if lo.is_some_and(|lo| x < lo) || hi.is_some_and(|hi| x > hi) {
            return Err(format!(
                "outside `{}`'s range [{}, {}] in its model description",
                quote(name),
                lo.map_or("-inf".into(), |v| v.to_string()),
                hi.map_or("inf".into(), |v| v.to_string())
            ));
        }
    }
    let vr = v.value_reference;
    let ty = v.base_type();
    let is_enum = matches!(v.kind, modeldescription::VariableKind::Enumeration(_));
    match (ty, value) {
        (BaseType::Real, toml::Value::Float(x)) => u.set_real(&[vr], &[*x]),
        (BaseType::Real, toml::Value::Integer(x)) => u.set_real(&[vr], &[*x as f64]),
        (BaseType::Integer, toml::Value::Integer(x)) => {
            let x = i32::try_from(*x).map_err(|_| "out of the fmi2Integer range".to_string())?;
            u.set_integer(&[vr], &[x])
        }
        (BaseType::Integer, toml::Value::String(s)) if is_enum => {
            // An Enumeration item by name (FMI 2.0 §2.2.3 TypeDefinitions).
            let x = enum_item(&md, v, s)?;
            u.set_integer(&[vr], &[x])
        }
        (BaseType::Boolean, toml::Value::Boolean(b)) => u.set_boolean(&[vr], &[*b]),
        (BaseType::String, toml::Value::String(s)) => u.set_string(vr, s),
        (ty, _) => {
            return Err(format!(
                "`{name}` is {}{:?}: give {}",
                if is_enum {
                    "an Enumeration, base type "
                } else {
                    ""
                },
                ty,
                match ty {
                    BaseType::Real => "a number",
                    BaseType::Integer if is_enum => "an integer or an item name",
                    BaseType::Integer => "an integer",
                    BaseType::Boolean => "true or false",
                    BaseType::String => "a string",
                }
            ))
        }
    }
    .map_err(|e| e.to_string())
}

/// The value of Enumeration item `item` of the declared type of `v`.
fn enum_item(
    md: &modeldescription::ModelDescription,
    v: &modeldescription::ScalarVariable,
    item: &str,
) -> Result<i32, String> {
    let modeldescription::VariableKind::Enumeration(e) = &v.kind else {
        return Err("not an Enumeration".into());
    };
    let ty = e.declared_type.as_deref().unwrap_or("");
    let st = md
        .type_definitions
        .iter()
        .find(|t| t.name == ty)
        .ok_or_else(|| format!("declared type `{ty}` not found"))?;
    let modeldescription::VariableKind::Enumeration(items) = &st.kind else {
        return Err(format!("declared type `{ty}` is not an Enumeration"));
    };
    items
        .items
        .iter()
        .find(|i| i.name == item)
        .map(|i| i.value)
        .ok_or_else(|| {
            format!(
                "`{item}` is not an item of `{ty}` ({})",
                items
                    .items
                    .iter()
                    .map(|i| i.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
}
