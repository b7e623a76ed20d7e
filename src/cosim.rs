//! `hotbed cosim SYSTEM.toml`: any FMI 2.0 co-simulation FMUs, alone or several, connected by a
//! system file, driven by one of the master's schemes. Not only hotbed's units.
//!
//! ```toml
//! t_end = 0.01          # s
//! step = 2.5e-5         # macro step, s (the last one is shortened to end at t_end)
//! scheme = "gauss_seidel"   # jacobi | gauss_seidel (units in the order listed) | iterative | ...
//! # Optional scheme options (defaults as in a scene's [coupling]):
//! extrapolate = false   # jacobi / gauss_seidel: extrapolate Real inputs linearly
//! relaxation = "aitken" # iterative: "constant", "aitken" or "iqn_ils"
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

mod links;
mod parameters;
mod record;
pub use crate::system;

pub use record::{FLUSH_EVERY, RECORD_BLOCK_LIMIT};
pub use system::{
    check, coupling, load, parse, ConnectionSpec, Keys, SystemFile, UnitSpec, MAX_NAME, MAX_STEPS,
    SSP_KEYS, TOML_KEYS,
};

use crate::master::coupling::System;
use crate::master::Scheme;
use crate::schemes::scheme_from_name;
use crate::units::{bounded, quote};
use record::{Column, Csv};
use std::path::{Path, PathBuf};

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
        // An SSP package is read by the format's own layer into the same SystemFile.
        let (dir, ssd) = crate::ssp::open(path).map_err(|e| bounded(&e))?;
        let spec = crate::ssp::system(&ssd, dir.path());
        let spec = spec.map_err(|e| bounded(&format!("{file}: {e}")))?;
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

/// The communication points `0 = t_0 < t_1 < ... < t_n = t_end`: whole steps, the last one
/// shortened so that it ends at `t_end` exactly (a remainder below 1e-9 steps is merged into
/// the step before, so no step is a rounding artefact). Each point is `k * step`, not a sum, so
/// no error accumulates.
pub fn communication_points(t_end: f64, step: f64) -> impl Iterator<Item = f64> {
    let n = ((t_end / step - 1e-9).ceil().max(1.0)) as u64;
    (0..=n).map(move |k| if k == n { t_end } else { k as f64 * step })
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
    check_bounded(spec, &file)?;
    let list: Vec<(&str, PathBuf)> = spec
        .units
        .iter()
        .map(|u| (u.name.as_str(), base.join(&u.fmu)))
        .collect();
    let units = crate::run::open_fmus(&list).map_err(|e| e.to_string())?;
    let links = links::connect(spec, &units, &file)?;
    let mut sys = System { units, links };
    parameters::set_all(spec, &mut sys, &file)?;
    let name = scheme.unwrap_or(&spec.scheme);
    let coupling = coupling(spec, name);
    let mut sch =
        scheme_from_name(name, &sys.units, &coupling).map_err(|e| format!("{file}: {e}"))?;
    sch.prepare(&mut sys).map_err(|e| format!("{file}: {e}"))?;
    initialise(spec, &mut sys, &file)?;
    let cols = record::columns(&file, &sys.units, &spec.record)?;
    // Streamed: memory stays small however many rows.
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let csv_path = out.join("cosim.csv");
    let mut csv = Csv::create(csv_path.clone())?;
    csv.header(&cols)?;
    csv.row(&mut sys, &cols, 0.0)?;
    // A signal now stops the loop after the step under way (and, past the grace, the units'
    // own loops), instead of the process at once.
    let _poll = crate::interrupt::PollGuard::new();
    let (mut result, terminate) = step_to_end(spec, &file, &mut sys, sch.as_mut(), &mut csv, &cols);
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

/// The stepping loop's own bound, for a spec that did not come through `load`: at most
/// MAX_MACRO_STEPS communication points, each later than the one before (step > 0).
fn check_bounded(spec: &SystemFile, file: &str) -> Result<(), String> {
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
    Ok(())
}

/// Set up, enter and exit initialisation on every unit, then check the gas properties that
/// units share.
fn initialise(spec: &SystemFile, sys: &mut System, file: &str) -> Result<(), String> {
    for u in sys.units.iter_mut() {
        // A unit refusing its parameters (a VTK interval of 1e-300 s) is named with the file.
        u.setup(0.0, Some(spec.t_end))
            .map_err(|e| format!("{file}: {e}"))?;
        u.enter_init().map_err(|e| format!("{file}: {e}"))?;
        u.exit_init().map_err(|e| format!("{file}: {e}"))?;
    }
    // Units sharing a declared gas property (hotbed's gas and DEM) must agree on it.
    crate::shared::check_shared(&mut sys.units).map_err(|e| format!("{file}: {e}"))
}

/// Advance the system macro step by macro step to `t_end`, a row of cosim.csv after each:
/// the run's result and whether the units are to be terminated (not after a failed or
/// interrupted step).
fn step_to_end(
    spec: &SystemFile,
    file: &str,
    sys: &mut System,
    sch: &mut dyn Scheme,
    csv: &mut Csv,
    cols: &[Column],
) -> (Result<(), String>, bool) {
    let csv_path = csv.path().to_path_buf();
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
        match sch.advance(sys, t, t_next - t) {
            Ok(_) => {
                if let Err(e) = csv.row(sys, cols, t_next) {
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
                        if let Err(e) = csv.row(sys, cols, time) {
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
    (result, terminate)
}
