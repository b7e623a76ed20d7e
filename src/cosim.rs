//! `hotbed cosim SYSTEM.toml`: any FMI 2.0 co-simulation FMUs, alone or several, connected by a
//! system file, driven by one of the master's schemes. Not only hotbed's units.
//!
//! ```toml
//! t_end = 0.01          # s
//! step = 2.5e-5         # macro step, s (the last one is shortened to end at t_end)
//! scheme = "gauss_seidel"   # jacobi | gauss_seidel (units in the order listed) | iterative | ...
//! # Optional scheme options (defaults as in a scene's [coupling]):
//! extrapolate = false   # jacobi / gauss_seidel: extrapolate Real inputs linearly
//! relaxation = "aitken" # iterative: "constant" or "aitken"
//! omega = 0.5           # iterative: relaxation factor in (0, 1]
//! tolerance = 1e-6      # iterative: scaled residual that ends a step's iterations
//! max_iterations = 10   # iterative: iterations per step at most
//! # Optional: what cosim.csv records (default: every output element of blocks up to 32).
//! record = ["gas.gas_mass", "dem.porosity[17]"]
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
//! # Optional parameters, set before initialisation: Real (a number), Integer (an integer),
//! # Enumeration (an integer or an item name), Boolean (true / false) or String.
//! [parameters]
//! "dem.vtk_interval" = 0.0
//! ```
//!
//! The system may also be an SSP 1.0 package (`hotbed cosim SYSTEM.ssp`, as `hotbed export SCENE
//! --ssp` writes): its components, connections and parameter bindings, stopTime as `t_end`, and
//! hotbed's annotation's step and scheme (see [`crate::ssp`]).
//!
//! Variables of every base type connect (output -> input of the same base type; Enumeration is
//! Integer) and are recorded. A name is a variable (`x`, or one element `y[2]` of an array) or
//! the base name of a block of consecutive value references (`porosity`, all its elements).
//!
//! Writes `<out>/cosim.csv` (header `t,unit.variable,...`, one column per recorded element under
//! its own name, so `y[1]` and `y[2]` keep their indices; Booleans as 1 / 0) at t = 0 and after
//! each macro step, streamed row by row (flushed at least every [`FLUSH_EVERY`]), so memory
//! stays small however long the run. A unit that asks to end the simulation (fmi2Discard with
//! fmi2Terminated) ends the run cleanly at its last successful time, as fmpy does; fmi2Terminate
//! is called on every unit before it is freed.
//!
//! SIGINT / SIGTERM stop the run after the macro step under way (the rows so far are in
//! cosim.csv; exit status 128 + the signal); a step of hotbed's units still running
//! [`crate::interrupt::STOP_GRACE`] later is cut short by the units themselves.

use crate::master::coupling::{Connections, System};
use crate::master::unit::{base_name, blocks, resolve, Block, CoSimUnit};
use crate::master::MasterError;
use crate::schemes::scheme_from_name;
use modeldescription::{BaseType, Causality};
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// Output blocks of at most this many elements are recorded element by element in cosim.csv
/// by default (`y[1]`, `y[2]`, ...); larger ones are field blocks, recorded only when named
/// in `record`.
pub const RECORD_BLOCK_LIMIT: usize = 32;

/// cosim.csv is flushed to the disk at least this often while a run goes on.
pub const FLUSH_EVERY: std::time::Duration = std::time::Duration::from_millis(200);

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
    /// Iterative scheme: "constant" or "aitken".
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
    /// variable of blocks up to [`RECORD_BLOCK_LIMIT`] elements.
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

fn split<'a>(file: &str, key: &str, s: &'a str) -> Result<(&'a str, &'a str), String> {
    s.split_once('.').ok_or_else(|| {
        format!(
            "{file}: {key} = \"{}\": write it as \"unit.variable\"",
            quote(s)
        )
    })
}

use crate::units::{bounded, quote};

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

/// An opened system: its spec, the folder its unit paths are relative to, and (for an SSP
/// package) the unpacked package, removed when this is dropped.
pub struct Opened {
    pub spec: SystemFile,
    pub base: PathBuf,
    pub dir: Option<crate::interrupt::TempDir>,
}

/// Open a system file (`.toml`) or an SSP 1.0 package (`.ssp`): parsed and passed through
/// the same [`check`].
pub fn open(path: &Path) -> Result<Opened, String> {
    let file = quote(&path.display().to_string());
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("ssp"))
    {
        let (dir, ssd) = crate::ssp::open(path).map_err(|e| bounded(&e))?;
        let spec =
            crate::ssp::system(&ssd, dir.path()).map_err(|e| bounded(&format!("{file}: {e}")))?;
        check(&spec, &file, &SSP_KEYS)?;
        return Ok(Opened {
            spec,
            base: dir.path().to_path_buf(),
            dir: Some(dir),
        });
    }
    let spec = load(path)?;
    let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
    Ok(Opened {
        spec,
        base,
        dir: None,
    })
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

/// The communication points `0 = t_0 < t_1 < ... < t_n = t_end`: whole steps, the last one
/// shortened so that it ends at `t_end` exactly (a remainder below 1e-9 steps is merged into
/// the step before, so no step is a rounding artefact). Each point is `k * step`, not a sum, so
/// no error accumulates.
pub fn communication_points(t_end: f64, step: f64) -> impl Iterator<Item = f64> {
    let n = ((t_end / step - 1e-9).ceil().max(1.0)) as u64;
    (0..=n).map(move |k| if k == n { t_end } else { k as f64 * step })
}

/// One recorded column: unit, header, base type, value reference.
struct Column {
    unit: usize,
    header: String,
    ty: BaseType,
    vr: u32,
}

/// Every element of `b` as (name, value reference), with its model-description name.
fn element_columns(u: &dyn CoSimUnit, k: usize, b: &Block, out: &mut Vec<Column>) {
    let md = u.description();
    for v in md.model_variables.iter().filter(|v| {
        v.base_type() == b.ty
            && v.value_reference >= b.first_vr
            && v.value_reference < b.first_vr + b.len as u32
            && (v.name == b.name || base_name(&v.name) == b.name)
    }) {
        out.push(Column {
            unit: k,
            header: format!("{}.{}", u.name(), v.name),
            ty: b.ty,
            vr: v.value_reference,
        });
    }
}

fn columns(
    file: &str,
    units: &[Box<dyn CoSimUnit>],
    record: &Option<Vec<String>>,
) -> Result<Vec<Column>, String> {
    let mut cols = Vec::new();
    match record {
        None => {
            for (k, u) in units.iter().enumerate() {
                for b in blocks(u.description()).values() {
                    if b.causality == Causality::Output && b.len <= RECORD_BLOCK_LIMIT {
                        element_columns(u.as_ref(), k, b, &mut cols);
                    }
                }
            }
        }
        Some(list) => {
            for item in list {
                let (un, vn) = split(file, "record", item)?;
                let k = units
                    .iter()
                    .position(|u| u.name() == un)
                    .ok_or_else(|| format!("{file}: record: \"{item}\": no unit named `{un}`"))?;
                let b = resolve(units[k].description(), vn).ok_or_else(|| {
                    format!("{file}: record: \"{item}\": `{un}` has no variable or block `{vn}`")
                })?;
                element_columns(units[k].as_ref(), k, &b, &mut cols);
            }
        }
    }
    Ok(cols)
}

/// A CSV field: numbers as they are, booleans 1/0, strings quoted when they need it.
fn csv_string(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// cosim.csv, written row by row.
struct Csv {
    path: PathBuf,
    w: std::io::BufWriter<std::fs::File>,
    flushed: std::time::Instant,
    line: String,
}

impl Csv {
    fn create(path: PathBuf) -> Result<Csv, String> {
        let f = std::fs::File::create(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Csv {
            path,
            w: std::io::BufWriter::new(f),
            flushed: std::time::Instant::now(),
            line: String::new(),
        })
    }

    /// Write the line (and clear it); flush when the last flush is [`FLUSH_EVERY`] old.
    fn put(&mut self) -> Result<(), String> {
        use std::io::Write;
        let r = self.w.write_all(self.line.as_bytes());
        self.line.clear();
        r.map_err(|e| format!("{}: {e}", self.path.display()))?;
        if self.flushed.elapsed() >= FLUSH_EVERY {
            self.flush()?;
        }
        Ok(())
    }

    /// Compute the row at `t` into the line and write it.
    fn row(&mut self, sys: &mut System, cols: &[Column], t: f64) -> Result<(), String> {
        row(sys, cols, t, &mut self.line).map_err(|e| e.to_string())?;
        self.put()
    }

    fn flush(&mut self) -> Result<(), String> {
        use std::io::Write;
        self.flushed = std::time::Instant::now();
        self.w
            .flush()
            .map_err(|e| format!("{}: {e}", self.path.display()))
    }
}

fn row(sys: &mut System, cols: &[Column], t: f64, csv: &mut String) -> Result<(), MasterError> {
    csv.push_str(&format!("{t}"));
    for c in cols {
        let u = &mut sys.units[c.unit];
        let cell = match c.ty {
            BaseType::Real => {
                let mut v = [0.0];
                u.get_real(&[c.vr], &mut v)?;
                format!("{}", v[0])
            }
            BaseType::Integer => {
                let mut v = [0];
                u.get_integer(&[c.vr], &mut v)?;
                format!("{}", v[0])
            }
            BaseType::Boolean => {
                let mut v = [false];
                u.get_boolean(&[c.vr], &mut v)?;
                (if v[0] { "1" } else { "0" }).to_string()
            }
            BaseType::String => csv_string(&u.get_strings(&[c.vr])?.pop().unwrap_or_default()),
        };
        csv.push(',');
        csv.push_str(&cell);
    }
    csv.push('\n');
    Ok(())
}

/// Element-wise connections `a.y[k] -> b.u[k]` that together cover a whole output block and a
/// whole input block, element for element in value-reference order, become one block link:
/// the same values move, with one get and one set call per block instead of one per element
/// (an SSD lists every element: 13 x cells connections for hotbed's units).
fn merge_element_pairs(
    units: &[Box<dyn CoSimUnit>],
    pairs: Vec<(usize, String, usize, String)>,
) -> Vec<(usize, String, usize, String)> {
    use std::collections::HashMap;
    let mut groups: HashMap<(usize, &str, usize, &str), Vec<usize>> = HashMap::new();
    for (i, (a, f, b, t)) in pairs.iter().enumerate() {
        let (bf, bt) = (base_name(f), base_name(t));
        if bf != f.as_str() && bt != t.as_str() {
            groups.entry((*a, bf, *b, bt)).or_default().push(i);
        }
    }
    let mut merged_at: HashMap<usize, (usize, String, usize, String)> = HashMap::new();
    let mut dropped = vec![false; pairs.len()];
    for ((a, bf, b, bt), idx) in groups {
        let (Some(of), Some(ot)) = (
            resolve(units[a].description(), bf),
            resolve(units[b].description(), bt),
        ) else {
            continue;
        };
        if of.len != idx.len() || ot.len != idx.len() || of.len < 2 {
            continue;
        }
        let mut seen = vec![false; of.len];
        let whole = idx.iter().all(|&i| {
            let (_, f, _, t) = &pairs[i];
            match (
                resolve(units[a].description(), f),
                resolve(units[b].description(), t),
            ) {
                (Some(x), Some(y)) if x.len == 1 && y.len == 1 => {
                    let k = x.first_vr.wrapping_sub(of.first_vr) as usize;
                    let ok = k < of.len
                        && y.first_vr.wrapping_sub(ot.first_vr) as usize == k
                        && !seen[k];
                    if ok {
                        seen[k] = true;
                    }
                    ok
                }
                _ => false,
            }
        });
        if whole {
            let first = idx.iter().copied().min().unwrap_or(0);
            for &i in &idx {
                dropped[i] = true;
            }
            merged_at.insert(first, (a, bf.to_string(), b, bt.to_string()));
        }
    }
    let mut out = Vec::new();
    for (i, p) in pairs.into_iter().enumerate() {
        if let Some(m) = merged_at.remove(&i) {
            out.push(m);
        } else if !dropped[i] {
            out.push(p);
        }
    }
    out
}

/// Open, connect, parameterise and run a system file (`.toml`, or an SSP 1.0 package `.ssp`:
/// see [`crate::ssp`]); returns the CSV path.
pub fn run(path: &Path, out: &Path, scheme: Option<&str>) -> Result<PathBuf, String> {
    let file = quote(&path.display().to_string());
    let opened = open(path)?;
    let r = run_system(&opened.spec, &opened.base, &file, out, scheme).map_err(|e| bounded(&e));
    drop(opened);
    r
}

/// Run a system (from a file named `file`; unit paths relative to `base`).
pub fn run_system(
    spec: &SystemFile,
    base: &Path,
    file: &str,
    out: &Path,
    scheme: Option<&str>,
) -> Result<PathBuf, String> {
    let file = file.to_string();
    // The stepping loop's own bound, for a spec that did not come through `load`: at most
    // MAX_MACRO_STEPS communication points, each later than the one before (step > 0).
    let n = (spec.t_end / spec.step - 1e-9).ceil();
    let bounded = spec.step > 0.0 && spec.t_end > 0.0 && n <= crate::scene::MAX_MACRO_STEPS;
    if !bounded {
        return Err(format!(
            "{file}: t_end = {} s with step = {:e} s is {n:.3e} macro steps: need 0 < step, \
             0 < t_end and at most {:e} steps",
            spec.t_end,
            spec.step,
            crate::scene::MAX_MACRO_STEPS
        ));
    }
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
        let merged = merge_element_pairs(&units, pairs);
        log::debug!(
            "{file}: {n} connections as {} links",
            merged.len(),
            n = spec.connections.len()
        );
        Connections::from_pairs(&units, &merged)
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
        set_parameter(u.as_mut(), vn, value).map_err(|e| {
            format!(
                "{file}: parameters.\"{}\" = {}: {e}",
                quote(key),
                quote(&value.to_string())
            )
        })?;
    }
    let name = scheme.unwrap_or(&spec.scheme);
    let coupling = coupling(spec, name);
    let mut sch =
        scheme_from_name(name, &sys.units, &coupling).map_err(|e| format!("{file}: {e}"))?;
    sch.prepare(&mut sys).map_err(|e| format!("{file}: {e}"))?;
    for u in sys.units.iter_mut() {
        // A unit refusing its parameters (a VTK interval of 1e-300 s) is named with the file.
        u.setup(0.0, Some(spec.t_end))
            .map_err(|e| format!("{file}: {e}"))?;
        u.enter_init().map_err(|e| format!("{file}: {e}"))?;
        u.exit_init().map_err(|e| format!("{file}: {e}"))?;
    }
    // Units sharing a declared gas property (hotbed's gas and DEM) must agree on it.
    crate::shared::check_shared(&mut sys.units).map_err(|e| format!("{file}: {e}"))?;
    let cols = columns(&file, &sys.units, &spec.record)?;
    // Streamed: memory stays small however many rows.
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let csv_path = out.join("cosim.csv");
    let mut csv = Csv::create(csv_path.clone())?;
    csv.line.push('t');
    for c in &cols {
        csv.line.push(',');
        csv.line.push_str(&csv_string(&c.header));
    }
    csv.line.push('\n');
    csv.put()?;
    csv.row(&mut sys, &cols, 0.0)?;
    // A signal now stops the loop after the step under way (and, past the grace, the units'
    // own loops), instead of the process at once.
    let _poll = crate::interrupt::PollGuard::new();
    let mut result = Ok(());
    let mut terminate = true;
    let mut pts = communication_points(spec.t_end, spec.step).peekable();
    while let (Some(t), Some(&t_next)) = (pts.next(), pts.peek()) {
        // Never a step that does not advance (step = 0 would loop forever).
        if t_next <= t || t_next.is_nan() {
            result = Err(format!(
                "{file}: step = {:e} s does not advance the time at t = {t} s",
                spec.step
            ));
            terminate = false;
            break;
        }
        match sch.advance(&mut sys, t, t_next - t) {
            Ok(_) => {
                if let Err(e) = csv.row(&mut sys, &cols, t_next) {
                    result = Err(e);
                    break;
                }
                if let Some(sig) = crate::interrupt::requested() {
                    result = Err(format!(
                        "{} received: stopped at t = {t_next} s; {} holds the rows up to then",
                        crate::interrupt::name(sig),
                        csv_path.display()
                    ));
                    break;
                }
            }
            Err(e) => {
                if let Some((unit, time)) = e.terminated() {
                    // FMI 2.0 §4.2.3: the unit asked to end the simulation; as fmpy does, stop
                    // cleanly and record its last successful time (if past the last row).
                    log::info!("{unit} asks to terminate the simulation at t = {time} s");
                    if time > t {
                        if let Err(e) = csv.row(&mut sys, &cols, time) {
                            result = Err(e);
                        }
                    }
                } else if let Some(sig) = crate::interrupt::requested() {
                    result = Err(format!(
                        "{} received: the step from t = {t} s was interrupted; {} holds the \
                         rows up to t = {t} s: {e}",
                        crate::interrupt::name(sig),
                        csv_path.display()
                    ));
                    terminate = false;
                } else {
                    result = Err(format!("stopped at t = {t} s: {e}"));
                    terminate = false;
                }
                break;
            }
        }
    }
    if terminate {
        for u in sys.units.iter_mut() {
            if let Err(e) = u.terminate() {
                if result.is_ok() {
                    result = Err(e.to_string());
                }
            }
        }
    }
    let flushed = csv.flush();
    result.and(flushed).map(|_| csv_path)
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
