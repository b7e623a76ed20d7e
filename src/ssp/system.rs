//! An SSD as the system `hotbed cosim` runs ([`crate::cosim::SystemFile`]): components as
//! units, connections oriented from the output, parameter bindings, stopTime and the step.

use super::describe::fmu_model_description;
use super::ssd::{Kind, Ssd, Value};
use crate::system::{ConnectionSpec, SystemFile, UnitSpec};
use crate::units::quote;
use std::path::Path;

/// The `hotbed cosim` system of an SSD unpacked in `dir`: its components as units, its
/// connections oriented from the output (by the connectors' kinds; as written when they are
/// not declared), its parameter bindings, stopTime as `t_end` (startTime must be 0), and the
/// step of hotbed's annotation or else the smallest DefaultExperiment stepSize of the FMUs.
pub fn system(ssd: &Ssd, dir: &Path) -> Result<SystemFile, String> {
    if ssd.start_time.is_some_and(|t| t != 0.0) {
        return Err(format!(
            "DefaultExperiment startTime = {}: hotbed cosim starts at 0 (startTime = 0 or absent)",
            ssd.start_time.unwrap_or_default()
        ));
    }
    let t_end = ssd
        .stop_time
        .ok_or("no DefaultExperiment stopTime: the end time is not given")?;
    let mut units = Vec::new();
    let mut step = ssd.step;
    for c in &ssd.components {
        if c.name.contains('.') {
            return Err(format!(
                "Component name `{}`: no `.` allowed",
                quote(&c.name)
            ));
        }
        let p = dir.join(&c.source);
        if step.is_none() {
            let md = fmu_model_description(&p)?;
            let s = md.default_experiment.and_then(|d| d.step_size);
            step = match (step, s) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            };
        }
        units.push(UnitSpec {
            name: c.name.clone(),
            fmu: p.display().to_string(),
        });
    }
    let step = step.ok_or(
        "no step size: neither hotbed's annotation nor any FMU's DefaultExperiment stepSize",
    )?;
    let kind = |el: &str, conn: &str| {
        ssd.components
            .iter()
            .find(|c| c.name == el)
            .and_then(|c| c.connectors.iter().find(|k| k.name == conn))
            .map(|k| k.kind)
    };
    let mut connections = Vec::new();
    for c in &ssd.connections {
        let mut from = (c.start_element.as_str(), c.start_connector.as_str());
        let mut to = (c.end_element.as_str(), c.end_connector.as_str());
        if kind(from.0, from.1) == Some(Kind::Input) || kind(to.0, to.1) == Some(Kind::Output) {
            std::mem::swap(&mut from, &mut to);
        }
        connections.push(ConnectionSpec {
            from: format!("{}.{}", from.0, from.1),
            to: format!("{}.{}", to.0, to.1),
        });
    }
    let mut parameters = toml::Table::new();
    for c in &ssd.components {
        for (n, v) in &c.parameters {
            let v = match v {
                Value::Real(x) => toml::Value::Float(*x),
                Value::Integer(x) => toml::Value::Integer(i64::from(*x)),
                Value::Boolean(b) => toml::Value::Boolean(*b),
                Value::String(s) | Value::Enumeration(s) => toml::Value::String(s.clone()),
            };
            parameters.insert(format!("{}.{n}", c.name), v);
        }
    }
    Ok(SystemFile {
        t_end,
        step,
        scheme: ssd.scheme.clone().unwrap_or_else(|| "gauss_seidel".into()),
        extrapolate: None,
        relaxation: None,
        omega: None,
        tolerance: None,
        max_iterations: None,
        record: None,
        units,
        connections,
        parameters,
    })
}
