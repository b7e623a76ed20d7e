//! `hotbed cosim SYSTEM.toml`: any FMI 2.0 co-simulation FMUs, alone or several, connected by a
//! system file, driven by one of the master's schemes. Not only hotbed's units.
//!
//! ```toml
//! t_end = 0.01          # s
//! step = 2.5e-5         # macro step, s
//! scheme = "gauss_seidel"   # jacobi | gauss_seidel (units in the order listed) | iterative | ...
//! [[unit]]
//! name = "dem"
//! fmu = "fmus/hotbed_dem.fmu"    # relative to this file
//! [[unit]]
//! name = "gas"
//! fmu = "fmus/hotbed_gas.fmu"
//! # Optional; without any, every output block feeds the input block of the same name.
//! [[connection]]
//! from = "gas.T_gas"
//! to = "dem.T_gas"
//! # Optional parameters, set before initialisation: Real, Integer, Boolean or String.
//! [parameters]
//! "dem.vtk_interval" = 0.0
//! ```
//!
//! Writes `<out>/cosim.csv` with every scalar Real output of every unit after each macro step.

use crate::master::coupling::{Connections, System};
use crate::master::schemes::scheme_from_name;
use crate::master::unit::{real_blocks, vr_of, CoSimUnit};
use crate::master::MasterError;
use modeldescription::BaseType;
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemFile {
    /// End time \[s\].
    pub t_end: f64,
    /// Macro step \[s\].
    pub step: f64,
    #[serde(default = "default_scheme")]
    pub scheme: String,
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

fn split<'a>(file: &str, key: &str, s: &'a str) -> Result<(&'a str, &'a str), String> {
    s.split_once('.')
        .ok_or_else(|| format!("{file}: {key} = \"{s}\": write it as \"unit.variable\""))
}

/// Read a system file; errors name the file, the key and the value.
pub fn load(path: &Path) -> Result<SystemFile, String> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{file}: {e}"))?;
    let sys: SystemFile = toml::from_str(&text).map_err(|e| format!("{file}: {e}"))?;
    if !(sys.step > 0.0 && sys.t_end >= sys.step) {
        return Err(format!(
            "{file}: step = {} and t_end = {}: need 0 < step <= t_end",
            sys.step, sys.t_end
        ));
    }
    if sys.units.is_empty() {
        return Err(format!("{file}: no [[unit]]"));
    }
    Ok(sys)
}

/// Open, connect, parameterise and run a system file; returns the CSV path.
pub fn run(path: &Path, out: &Path, scheme: Option<&str>) -> Result<PathBuf, String> {
    let file = path.display().to_string();
    let spec = load(path)?;
    let base = path.parent().unwrap_or(Path::new("."));
    let list: Vec<(&str, PathBuf)> = spec
        .units
        .iter()
        .map(|u| (u.name.as_str(), base.join(&u.fmu)))
        .collect();
    let units = crate::run::open_fmus(&list).map_err(|e| e.to_string())?;
    let links = if spec.connections.is_empty() {
        Connections::by_name(&units)
    } else {
        let index = |n: &str, key: &str| {
            units
                .iter()
                .position(|u| u.name() == n)
                .ok_or_else(|| format!("{file}: {key}: no unit named `{n}`"))
        };
        let mut pairs = Vec::new();
        for c in &spec.connections {
            let (fu, fv) = split(&file, "connection.from", &c.from)?;
            let (tu, tv) = split(&file, "connection.to", &c.to)?;
            pairs.push((
                index(fu, "connection.from")?,
                fv.to_string(),
                index(tu, "connection.to")?,
                tv.to_string(),
            ));
        }
        Connections::from_pairs(&units, &pairs)
    }
    .map_err(|e| format!("{file}: {e}"))?;
    let mut sys = System { units, links };
    for (key, value) in &spec.parameters {
        let (un, vn) = split(&file, "parameters", key)?;
        let u = sys
            .units
            .iter_mut()
            .find(|u| u.name() == un)
            .ok_or_else(|| format!("{file}: parameters.\"{key}\": no unit named `{un}`"))?;
        set_parameter(u.as_mut(), vn, value)
            .map_err(|e| format!("{file}: parameters.\"{key}\" = {value}: {e}"))?;
    }
    let mut coupling = crate::scene::Coupling::default();
    let name = scheme.unwrap_or(&spec.scheme);
    coupling.scheme = name.to_string();
    let mut sch = scheme_from_name(name, &sys.units, &coupling).map_err(|e| e.to_string())?;
    for u in sys.units.iter_mut() {
        u.setup(0.0, Some(spec.t_end)).map_err(|e| e.to_string())?;
        u.enter_init().map_err(|e| e.to_string())?;
        u.exit_init().map_err(|e| e.to_string())?;
    }
    // Every scalar Real output of every unit.
    let mut cols: Vec<(usize, String, u32)> = Vec::new();
    for (k, u) in sys.units.iter().enumerate() {
        for (n, b) in real_blocks(u.description()) {
            if b.len == 1 && b.causality == modeldescription::Causality::Output {
                cols.push((k, format!("{}.{n}", u.name()), b.first_vr));
            }
        }
    }
    let mut csv = String::from("t");
    for c in &cols {
        csv.push(',');
        csv.push_str(&c.1);
    }
    csv.push('\n');
    let n = (spec.t_end / spec.step).round() as usize;
    let row = |sys: &mut System, t: f64, csv: &mut String| -> Result<(), MasterError> {
        csv.push_str(&format!("{t}"));
        for (k, _, vr) in &cols {
            let mut v = [0.0];
            sys.units[*k].get_real(&[*vr], &mut v)?;
            csv.push_str(&format!(",{}", v[0]));
        }
        csv.push('\n');
        Ok(())
    };
    row(&mut sys, 0.0, &mut csv).map_err(|e| e.to_string())?;
    let mut result = Ok(());
    for k in 0..n {
        let t = k as f64 * spec.step;
        if let Err(e) = sch.advance(&mut sys, t, spec.step) {
            result = Err(format!("stopped at t = {t} s: {e}"));
            break;
        }
        row(&mut sys, t + spec.step, &mut csv).map_err(|e| e.to_string())?;
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let csv_path = out.join("cosim.csv");
    std::fs::write(&csv_path, csv).map_err(|e| format!("{}: {e}", csv_path.display()))?;
    result.map(|_| csv_path)
}

fn set_parameter(u: &mut dyn CoSimUnit, name: &str, value: &toml::Value) -> Result<(), String> {
    let md = u.description().clone();
    match value {
        toml::Value::String(s) => {
            let vr = vr_of(&md, name, BaseType::String).ok_or("no String variable of that name")?;
            u.set_string(vr, s).map_err(|e| e.to_string())
        }
        toml::Value::Float(_) | toml::Value::Integer(_) => {
            let x = value
                .as_float()
                .unwrap_or_else(|| value.as_integer().unwrap_or(0) as f64);
            let vr = vr_of(&md, name, BaseType::Real).ok_or("no Real variable of that name")?;
            u.set_real(&[vr], &[x]).map_err(|e| e.to_string())
        }
        _ => Err("only numbers and strings are supported".into()),
    }
}
