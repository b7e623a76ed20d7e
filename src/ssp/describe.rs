//! The SSD of a set of co-simulation FMUs, from their model descriptions: every input,
//! output and parameter a connector, outputs connected to inputs of the same name, parameters
//! bound to their start values.

use super::ssd::{Component, Connection, Connector, Kind, Ssd, Value};
use crate::master::archive;
use modeldescription::{Causality, ModelDescription, VariableKind};
use std::io::Read;
use std::path::Path;

/// The model description inside a `.fmu` file.
pub fn fmu_model_description(fmu: &Path) -> Result<ModelDescription, String> {
    let f = std::fs::File::open(fmu).map_err(|e| format!("{}: {e}", fmu.display()))?;
    let mut z = zip::ZipArchive::new(f).map_err(|e| format!("{}: {e}", fmu.display()))?;
    let mut entry = z
        .by_name("modelDescription.xml")
        .map_err(|e| format!("{}: modelDescription.xml: {e}", fmu.display()))?;
    let mut text = String::new();
    entry
        .by_ref()
        .take(archive::MAX_ENTRY_BYTES)
        .read_to_string(&mut text)
        .map_err(|e| format!("{}: modelDescription.xml: {e}", fmu.display()))?;
    ModelDescription::from_xml(&text).map_err(|e| format!("{}: {e}", fmu.display()))
}

/// The SSD of co-simulation FMUs `(instance name, .fmu file)`, each packaged as
/// `resources/<file name>`: every input, output and parameter a connector; every output
/// element connected to the input element of the same name and base type on each other
/// component; every parameter bound to its start value.
pub fn describe(
    name: &str,
    fmus: &[(&str, &Path)],
    t_end: f64,
    step: Option<f64>,
    scheme: Option<&str>,
) -> Result<Ssd, String> {
    let mut mds = Vec::new();
    for (inst, path) in fmus {
        if inst.is_empty() || inst.contains('.') {
            return Err(format!(
                "component name `{inst}`: must be non-empty without `.`"
            ));
        }
        mds.push(fmu_model_description(path)?);
    }
    let mut ssd = Ssd {
        name: name.to_string(),
        start_time: Some(0.0),
        stop_time: Some(t_end),
        step,
        scheme: scheme.map(str::to_string),
        ..Ssd::default()
    };
    for ((inst, path), md) in fmus.iter().zip(&mds) {
        let file = path
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .ok_or_else(|| format!("{}: no file name", path.display()))?;
        let mut c = Component {
            name: inst.to_string(),
            source: format!("resources/{file}"),
            connectors: Vec::new(),
            parameters: Vec::new(),
        };
        for v in &md.model_variables {
            let kind = match v.causality {
                Causality::Input => Kind::Input,
                Causality::Output => Kind::Output,
                Causality::Parameter => Kind::Parameter,
                Causality::CalculatedParameter => Kind::CalculatedParameter,
                _ => continue,
            };
            c.connectors.push(Connector {
                name: v.name.clone(),
                kind,
                ty: Some(v.base_type()),
            });
            if kind == Kind::Parameter {
                let value = match &v.kind {
                    VariableKind::Real(a) => a.start.map(Value::Real),
                    VariableKind::Integer(a) => a.start.map(Value::Integer),
                    VariableKind::Enumeration(a) => a.start.map(Value::Integer),
                    VariableKind::Boolean(a) => a.start.map(Value::Boolean),
                    VariableKind::String(a) => a.start.clone().map(Value::String),
                };
                if let Some(value) = value {
                    c.parameters.push((v.name.clone(), value));
                }
            }
        }
        ssd.components.push(c);
    }
    for (a, ma) in mds.iter().enumerate() {
        for (b, mb) in mds.iter().enumerate() {
            if a == b {
                continue;
            }
            let inputs = mb.name_index();
            for v in &ma.model_variables {
                if v.causality != Causality::Output {
                    continue;
                }
                if let Some(&i) = inputs.get(v.name.as_str()) {
                    let w = &mb.model_variables[i];
                    if w.causality == Causality::Input && w.base_type() == v.base_type() {
                        ssd.connections.push(Connection {
                            start_element: fmus[a].0.to_string(),
                            start_connector: v.name.clone(),
                            end_element: fmus[b].0.to_string(),
                            end_connector: w.name.clone(),
                        });
                    }
                }
            }
        }
    }
    Ok(ssd)
}
