//! ModelVariables (ScalarVariables: causality, variability, initial, the type element, unique
//! value references per base type) and ModelStructure (Outputs, Derivatives, InitialUnknowns:
//! indices within the variable list, dependencies and their kinds).

use super::sections::{parse_kind, parse_tools};
use super::xml::{unexpected, Elem, Parser};
use crate::error::Error;
use crate::types::*;
use std::collections::HashMap;

const CAUSALITIES: &[(&str, Causality)] = &[
    ("parameter", Causality::Parameter),
    ("calculatedParameter", Causality::CalculatedParameter),
    ("input", Causality::Input),
    ("output", Causality::Output),
    ("local", Causality::Local),
    ("independent", Causality::Independent),
];

const VARIABILITIES: &[(&str, Variability)] = &[
    ("constant", Variability::Constant),
    ("fixed", Variability::Fixed),
    ("tunable", Variability::Tunable),
    ("discrete", Variability::Discrete),
    ("continuous", Variability::Continuous),
];

const INITIALS: &[(&str, Initial)] = &[
    ("exact", Initial::Exact),
    ("approx", Initial::Approx),
    ("calculated", Initial::Calculated),
];

const DEPENDENCY_KINDS: &[(&str, DependencyKind)] = &[
    ("dependent", DependencyKind::Dependent),
    ("constant", DependencyKind::Constant),
    ("fixed", DependencyKind::Fixed),
    ("tunable", DependencyKind::Tunable),
    ("discrete", DependencyKind::Discrete),
];

/// ModelVariables; also checks value references are unique per base type (Enumeration shares
/// Integer's), and that `derivative` indices exist.
pub(super) fn parse_model_variables<'a>(
    p: &mut Parser<'a>,
    e: &Elem<'a>,
) -> Result<Vec<ScalarVariable>, Error> {
    let mut vars: Vec<ScalarVariable> = Vec::new();
    // Per base type: value reference -> index of the first variable using it.
    let mut seen: [HashMap<u32, usize>; 4] = Default::default();
    let mut derivative_offsets = Vec::new();
    while let Some(v) = p.next_child(e)? {
        if v.name != "ScalarVariable" {
            return Err(unexpected(p, &v, e.name));
        }
        let name = v.req_str(p, "name")?;
        let value_reference = v.req_u32(p, "valueReference")?;
        let description = v.opt_str(p, "description")?;
        let causality = v.opt_enum(p, "causality", CAUSALITIES)?.unwrap_or_default();
        let variability = v
            .opt_enum(p, "variability", VARIABILITIES)?
            .unwrap_or_default();
        let initial = v.opt_enum(p, "initial", INITIALS)?;
        let can_handle = v.opt_bool(p, "canHandleMultipleSetPerTimeInstant")?;
        let mut kind = None;
        let mut annotations = Vec::new();
        while let Some(c) = p.next_child(&v)? {
            if c.name == "Annotations" {
                annotations = parse_tools(p, &c)?;
                continue;
            }
            let deriv = c.raw("derivative").map(|(_, o)| o);
            match parse_kind(p, &c, false)? {
                Some(_) if kind.is_some() => {
                    return Err(p.err(
                        c.offset,
                        v.name,
                        format!(
                            "second type element <{}> in variable '{name}': a ScalarVariable has \
                             exactly one of Real, Integer, Boolean, String, Enumeration",
                            c.name
                        ),
                    ))
                }
                Some(k) => {
                    if let (Some(o), VariableKind::Real(r)) = (deriv, &k) {
                        derivative_offsets.push((vars.len(), r.derivative.unwrap_or(0), o));
                    }
                    kind = Some(k)
                }
                None => return Err(unexpected(p, &c, v.name)),
            }
        }
        let kind = kind.ok_or_else(|| {
            p.err(
                v.offset,
                v.name,
                format!(
                    "variable '{name}' has no type element (Real, Integer, Boolean, String or \
                     Enumeration)"
                ),
            )
        })?;
        let bt = kind.base_type();
        if let Some(&first) = seen[bt as usize].get(&value_reference) {
            let off = v.raw("valueReference").map_or(v.offset, |(_, o)| o);
            return Err(p.err(
                off,
                v.name,
                format!(
                    "duplicate valueReference {value_reference}: {bt:?} variables '{}' and \
                     '{name}' share it",
                    vars[first].name
                ),
            ));
        }
        seen[bt as usize].insert(value_reference, vars.len());
        vars.push(ScalarVariable {
            name,
            value_reference,
            description,
            causality,
            variability,
            initial,
            can_handle_multiple_set_per_time_instant: can_handle,
            kind,
            annotations,
        });
    }
    let n = vars.len();
    for (i, d, o) in derivative_offsets {
        if d == 0 || d as usize > n {
            return Err(p.err(
                o,
                "Real",
                format!(
                    "derivative=\"{d}\" of variable '{}' is not an index in 1..={n}",
                    vars[i].name
                ),
            ));
        }
    }
    Ok(vars)
}

fn parse_unknowns<'a>(
    p: &mut Parser<'a>,
    e: &Elem<'a>,
    n_vars: usize,
) -> Result<Vec<Unknown>, Error> {
    let mut unknowns = Vec::new();
    while let Some(u) = p.next_child(e)? {
        if u.name != "Unknown" {
            return Err(unexpected(p, &u, e.name));
        }
        let index = u.req_u32(p, "index")?;
        if index == 0 || index as usize > n_vars {
            let off = u.raw("index").map_or(u.offset, |(_, o)| o);
            return Err(p.err(
                off,
                u.name,
                format!("index=\"{index}\" is not a ScalarVariable index in 1..={n_vars}"),
            ));
        }
        // "" parses to Some(empty): depends on nothing; absent stays None: depends on everything.
        let dependencies = u.opt_parse(p, "dependencies", "a list of indices", |s| {
            s.split_ascii_whitespace()
                .map(|x| {
                    x.parse::<u32>()
                        .ok()
                        .filter(|&i| i >= 1 && i as usize <= n_vars)
                })
                .collect::<Option<Vec<u32>>>()
        });
        let dependencies = dependencies.map_err(|err| match err {
            Error::Parse {
                line,
                column,
                element,
                message,
            } => Error::Parse {
                line,
                column,
                element,
                message: format!("{message} in 1..={n_vars}"),
            },
            other => other,
        })?;
        let kinds = u.opt_parse(p, "dependenciesKind", "a list of dependency kinds", |s| {
            s.split_ascii_whitespace()
                .map(|x| {
                    DEPENDENCY_KINDS
                        .iter()
                        .find(|(k, _)| *k == x)
                        .map(|&(_, k)| k)
                })
                .collect::<Option<Vec<_>>>()
        })?;
        if let Some(k) = &kinds {
            let n_deps = dependencies.as_ref().map(Vec::len);
            if n_deps != Some(k.len()) {
                let off = u.raw("dependenciesKind").map_or(u.offset, |(_, o)| o);
                return Err(p.err(
                    off,
                    u.name,
                    format!(
                        "dependenciesKind has {} entries but dependencies has {}",
                        k.len(),
                        n_deps.map_or("none (attribute absent)".to_string(), |n| n.to_string())
                    ),
                ));
            }
        }
        p.no_children(&u)?;
        unknowns.push(Unknown {
            index,
            dependencies,
            dependencies_kind: kinds,
        });
    }
    Ok(unknowns)
}

pub(super) fn parse_model_structure<'a>(
    p: &mut Parser<'a>,
    e: &Elem<'a>,
    n_vars: usize,
) -> Result<ModelStructure, Error> {
    let mut ms = ModelStructure::default();
    while let Some(c) = p.next_child(e)? {
        match c.name {
            "Outputs" => ms.outputs = parse_unknowns(p, &c, n_vars)?,
            "Derivatives" => ms.derivatives = parse_unknowns(p, &c, n_vars)?,
            "InitialUnknowns" => ms.initial_unknowns = parse_unknowns(p, &c, n_vars)?,
            _ => return Err(unexpected(p, &c, e.name)),
        }
    }
    Ok(ms)
}
