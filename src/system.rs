//! The system a `hotbed cosim` run is given: [`SystemFile`] (a system file's fields, or an SSP
//! package's read into them), [`load`] / [`parse`] of the TOML form and the [`check`] every
//! system passes before a unit is opened, and the scheme options over a scene's defaults.

use crate::units::{bounded, quote};
use serde::Deserialize;
use std::path::Path;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemFile {
    /// End time \[s\]. The last macro step is shortened to end there exactly.
    pub t_end: f64,
    /// Macro step \[s\].
    pub step: f64,
    #[serde(default = "default_scheme")]
    pub scheme: String,
    /// Extrapolate Real inputs linearly from the last two exchanges (jacobi, gauss_seidel).
    #[serde(default)]
    pub extrapolate: Option<bool>,
    /// Iterative scheme: "constant", "aitken" or "iqn_ils".
    #[serde(default)]
    pub relaxation: Option<String>,
    /// Iterative scheme: relaxation factor (the start value for Aitken), in (0, 1].
    #[serde(default)]
    pub omega: Option<f64>,
    /// Iterative scheme: scaled residual at which a macro step's iteration stops.
    #[serde(default)]
    pub tolerance: Option<f64>,
    /// Iterative scheme: iterations per macro step at most.
    #[serde(default)]
    pub max_iterations: Option<usize>,
    /// What cosim.csv records, `unit.variable` or `unit.block` each; default every output
    /// variable of blocks up to [`super::RECORD_BLOCK_LIMIT`] elements.
    #[serde(default)]
    pub record: Option<Vec<String>>,
    #[serde(rename = "unit")]
    pub units: Vec<UnitSpec>,
    #[serde(default, rename = "connection")]
    pub connections: Vec<ConnectionSpec>,
    #[serde(default)]
    pub parameters: toml::Table,
}

fn default_scheme() -> String {
    "gauss_seidel".into()
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitSpec {
    pub name: String,
    pub fmu: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConnectionSpec {
    /// `unit.output`
    pub from: String,
    /// `unit.input`
    pub to: String,
}

/// `unit.variable` split at its first `.`; an error names the file and key otherwise.
pub(super) fn split<'a>(file: &str, key: &str, s: &'a str) -> Result<(&'a str, &'a str), String> {
    s.split_once('.').ok_or_else(|| {
        format!(
            "{file}: {key} = \"{}\": write it as \"unit.variable\"",
            quote(s)
        )
    })
}

/// Most macro steps of a system (as of a scene: [`crate::scene::MAX_MACRO_STEPS`]).
pub const MAX_STEPS: f64 = crate::scene::MAX_MACRO_STEPS;
/// Longest unit name.
pub const MAX_NAME: usize = 200;

/// The names a system's checks give its fields: a system file's keys, or an SSP package's
/// elements and attributes.
pub struct Keys {
    pub t_end: &'static str,
    pub step: &'static str,
    pub unit: &'static str,
    pub connection: &'static str,
    pub parameters: &'static str,
}

/// A system file's own keys.
pub const TOML_KEYS: Keys = Keys {
    t_end: "t_end",
    step: "step",
    unit: "unit",
    connection: "connection",
    parameters: "parameters",
};

/// An SSP package's names for the same fields.
pub const SSP_KEYS: Keys = Keys {
    t_end: "DefaultExperiment stopTime",
    step: "stepSize",
    unit: "Component",
    connection: "Connection",
    parameters: "ParameterBinding",
};

/// Read a system file; errors name the file, the key and the value.
pub fn load(path: &Path) -> Result<SystemFile, String> {
    let file = quote(&path.display().to_string());
    let text = std::fs::read_to_string(path).map_err(|e| format!("{file}: {e}"))?;
    parse(&text, &file)
}

/// Parse a system file's text (`file` names it in errors) and [`check`] it.
pub fn parse(text: &str, file: &str) -> Result<SystemFile, String> {
    let sys: SystemFile = toml::from_str(text)
        .map_err(|e| format!("{file}: {}", crate::units::toml_message(text, &e)))?;
    check(&sys, file, &TOML_KEYS)?;
    Ok(sys)
}

/// The checks every system passes before the master opens a unit, whether it comes from a
/// system file or an SSP package (the same as a scene's where they share a field): step and
/// end time finite and positive, at most [`MAX_STEPS`] macro steps; the coupling options in
/// their ranges; unit names non-empty, without `.`, unique; every `unit.variable` of the
/// connections, `record` and `[parameters]` naming a unit of the system; each input fed by one
/// connection at most; parameter values finite, of a type a variable can take. What needs
/// the model descriptions (causality, types, ranges) is checked as they are set.
pub fn check(sys: &SystemFile, file: &str, k: &Keys) -> Result<(), String> {
    let bad = |key: &str, value: &dyn std::fmt::Display, why: &str| -> Result<(), String> {
        Err(bounded(&format!(
            "{file}: {key} = {}: {why}",
            quote(&value.to_string())
        )))
    };
    // Numbers as written back (`1e-300`, not 300 zeros).
    let (step, t_end) = (format!("{:?}", sys.step), format!("{:?}", sys.t_end));
    if !(sys.step > 0.0 && sys.step.is_finite()) {
        bad(k.step, &step, "must be a positive finite time step [s]")?;
    }
    if !(sys.t_end > 0.0 && sys.t_end.is_finite()) {
        bad(k.t_end, &t_end, "must be a positive finite end time [s]")?;
    }
    let steps = sys.t_end / sys.step;
    if steps.is_nan() || steps > MAX_STEPS {
        bad(
            k.step,
            &step,
            &format!(
                "{steps:.3e} macro steps to {} = {t_end} s: more than {MAX_STEPS:e}, the run would not end",
                k.t_end
            ),
        )?;
    }
    let scheme = &sys.scheme;
    crate::scene::check_coupling_options(&coupling(sys, scheme), file)
        .map_err(|e| bounded(&e.to_string()))?;
    if sys.units.is_empty() {
        return Err(format!(
            "{file}: no {} (a system needs one unit at least)",
            k.unit
        ));
    }
    let mut names = std::collections::HashSet::new();
    for (n, u) in sys.units.iter().enumerate() {
        let key = format!("{}[{n}].name", k.unit);
        if u.name.trim().is_empty() || u.name.contains('.') || u.name.len() > MAX_NAME {
            bad(
                &key,
                &format!("\"{}\"", u.name),
                &format!("a unit name is 1 to {MAX_NAME} bytes without `.`"),
            )?;
        }
        if u.name.chars().any(char::is_control) {
            bad(
                &key,
                &format!("\"{}\"", u.name),
                "no control characters in a name",
            )?;
        }
        if !names.insert(u.name.as_str()) {
            bad(
                &key,
                &format!("\"{}\"", u.name),
                "two units of that name: names must be unique",
            )?;
        }
        if u.fmu.trim().is_empty() {
            bad(
                &format!("{}[{n}].fmu", k.unit),
                &"\"\"",
                "a unit needs its FMU",
            )?;
        }
    }
    let known = |key: &str, s: &str| -> Result<(), String> {
        let (un, _) = split(file, key, s)?;
        if !names.contains(un) {
            bad(
                key,
                &format!("\"{s}\""),
                &format!("no unit named `{}`", quote(un)),
            )?;
        }
        Ok(())
    };
    let mut fed = std::collections::HashMap::new();
    for (n, c) in sys.connections.iter().enumerate() {
        known(&format!("{}[{n}].from", k.connection), &c.from)?;
        known(&format!("{}[{n}].to", k.connection), &c.to)?;
        if let Some(first) = fed.insert(c.to.as_str(), c.from.as_str()) {
            bad(
                &format!("{}[{n}].to", k.connection),
                &format!("\"{}\"", c.to),
                &format!(
                    "already connected from \"{}\": an input takes one connection",
                    quote(first)
                ),
            )?;
        }
    }
    for item in sys.record.iter().flatten() {
        known("record", item)?;
    }
    for (key, value) in &sys.parameters {
        let at = format!("{}.\"{}\"", k.parameters, quote(key));
        known(&at, key)?;
        match value {
            toml::Value::Float(x) if !x.is_finite() => {
                bad(&at, value, "a parameter must be a finite number")?
            }
            toml::Value::Float(_)
            | toml::Value::Integer(_)
            | toml::Value::Boolean(_)
            | toml::Value::String(_) => {}
            _ => bad(
                &at,
                value,
                "give a number, an integer, true / false or a string",
            )?,
        }
    }
    Ok(())
}

/// The scheme options of a system file over the defaults.
pub fn coupling(spec: &SystemFile, scheme: &str) -> crate::scene::Coupling {
    let mut c = crate::scene::Coupling {
        scheme: scheme.to_string(),
        ..Default::default()
    };
    if let Some(x) = spec.extrapolate {
        c.extrapolate = x;
    }
    if let Some(x) = &spec.relaxation {
        c.relaxation = x.clone();
    }
    if let Some(x) = spec.omega {
        c.omega = x;
    }
    if let Some(x) = spec.tolerance {
        c.tolerance = x;
    }
    if let Some(x) = spec.max_iterations {
        c.max_iterations = x;
    }
    c
}
