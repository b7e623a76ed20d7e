//! `hotbed run`: a scene end to end through both units and the master.
//!
//! Writes into the output folder: `series.csv` (bubble and bed scalars against time),
//! `vtk/` (particle and gas-grid snapshots written by the units themselves), PNG plots and
//! `summary.json`. On a unit error it stops cleanly, writes what it has, names the unit and its
//! logged message, and serialises the last good states into `resume/`.

use crate::grid::Grid;
use crate::master::coupling::{Connections, System};
use crate::master::fmu::Fmu;
use crate::master::inprocess::InProcess;
use crate::master::unit::{real_blocks, vr_of, CoSimUnit, FmuUnit};
use crate::master::{FmuInstance, MasterError};
use crate::scene::Scene;
use crate::schemes::scheme_from_name;
use crate::stages::Stage;
use modeldescription::BaseType;
use std::path::{Path, PathBuf};
use std::sync::Arc;

mod probe;
mod series;
mod stepping;

pub use probe::write_outputs;
pub use stepping::run_units;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Master(#[from] MasterError),
    #[error(transparent)]
    Export(#[from] crate::export::ExportError),
    #[error("{0}")]
    Io(String),
    #[error("the run stopped at t = {time} s: {source}; results so far are in {out}; {resume}")]
    Stopped {
        time: f64,
        out: String,
        source: MasterError,
        /// How to resume (or that no checkpoint exists).
        resume: String,
    },
    #[error("{} at t = {time} s: a final checkpoint and the outputs are in {out}{}; continue with `--resume {out}`", crate::interrupt::name(*signal), outputs.as_ref().map(|e| format!(" (except: {e})")).unwrap_or_default())]
    Interrupted {
        signal: i32,
        time: f64,
        out: String,
        /// Output files that could not be written.
        outputs: Option<String>,
    },
}

/// How to run a scene (CLI flags override the scene).
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    pub scheme: Option<String>,
    pub macro_step: Option<f64>,
    pub t_end: Option<f64>,
    pub out_dir: Option<PathBuf>,
    /// Couple the Rust units directly instead of through their FMUs.
    pub in_process: bool,
    /// No progress bar, no plots (tests, benchmarks).
    pub quiet: bool,
    /// Skip plots and VTK (benchmarks).
    pub no_output: bool,
    /// Resume the run whose output folder this is, from its newest valid checkpoint.
    pub resume: Option<PathBuf>,
    /// Write no checkpoints (benchmarks).
    pub no_checkpoints: bool,
    /// Override `output.checkpoint_interval` \[s of wall time\].
    pub checkpoint_interval: Option<f64>,
    /// Never start over on top of a previous run (its `series.csv` or checkpoints): without
    /// `resume` that folder is moved aside to `<out>.previous-<N>` first. `hotbed run` and
    /// campaigns set it; library callers that reuse a scratch folder leave it false (the folder
    /// is then overwritten).
    pub refuse_overwrite: bool,
    /// Record frames for `animation.gif` (see [`ANIMATION_FRAMES`]).
    pub animate: bool,
}

/// About how many frames `animate` records over a run (never more often than series rows).
pub const ANIMATION_FRAMES: f64 = 100.0;

impl RunOptions {
    /// Wall seconds between checkpoints: `--checkpoint-interval`, else the scene's.
    pub fn interval(&self, scene: &Scene) -> f64 {
        self.checkpoint_interval
            .unwrap_or(scene.output.checkpoint_interval)
    }
}

/// Resources for a unit: the scene and, for the DEM, the settled bed.
pub fn unit_resources(scene: &Scene, unit: &str) -> Result<crate::export::Resources, RunError> {
    match unit {
        "dem" => Ok(crate::export::dem_resources(scene)?),
        _ => Ok(Vec::new()),
    }
}

/// Instantiate both units: through their FMUs (exported into `out/fmu`) or in process.
pub fn make_units(
    scene: &Scene,
    out: &Path,
    in_process: bool,
) -> Result<Vec<Box<dyn CoSimUnit>>, RunError> {
    if !in_process {
        crate::export::check_unit_libraries()?;
    }
    // The bed is built (settled, fluidised) from `scene` as given: its stages checkpoint every
    // output.checkpoint_interval of wall time (the bed cache keys do not hold the interval).
    let gas_res = unit_resources(scene, "gas")?;
    let dem_res = unit_resources(scene, "dem")?;
    // The checkpoint interval is the master's business: kept out of the units' scene (their
    // GUIDs hash it), so a resume with another interval still loads their states.
    let mut unit_scene = scene.clone();
    unit_scene.output.checkpoint_interval = 0.0;
    let scene = &unit_scene;
    let io = |e: std::io::Error| RunError::Io(format!("{}: {e}", out.display()));
    if in_process {
        let stage = |name: &str, extra: &crate::export::Resources| -> Result<PathBuf, RunError> {
            let dir = out.join("inprocess").join(name);
            std::fs::create_dir_all(&dir).map_err(io)?;
            std::fs::write(dir.join("scene.toml"), scene.to_toml()).map_err(io)?;
            for (n, b) in extra {
                std::fs::write(dir.join(n), b).map_err(io)?;
            }
            Ok(dir)
        };
        let g = stage("gas", &gas_res)?;
        let d = stage("dem", &dem_res)?;
        let gas = InProcess::<crate::gas::GasUnit>::new("gas", &g).map_err(MasterError::from)?;
        let dem = InProcess::<crate::dem::DemUnit>::new("dem", &d).map_err(MasterError::from)?;
        return Ok(vec![Box::new(gas), Box::new(dem)]);
    }
    let fmu_dir = out.join("fmu");
    let gas_fmu = crate::export::export_unit::<crate::gas::GasUnit>(scene, gas_res, &fmu_dir)?;
    let dem_fmu = crate::export::export_unit::<crate::dem::DemUnit>(scene, dem_res, &fmu_dir)?;
    open_fmus(&[("gas", gas_fmu), ("dem", dem_fmu)])
}

/// Open and instantiate FMU files, each under the given instance name.
pub fn open_fmus(list: &[(&str, PathBuf)]) -> Result<Vec<Box<dyn CoSimUnit>>, RunError> {
    let mut units: Vec<Box<dyn CoSimUnit>> = Vec::new();
    for (name, path) in list {
        let fmu = Arc::new(Fmu::open(path).map_err(MasterError::from)?);
        let inst = FmuInstance::instantiate(fmu, name).map_err(MasterError::from)?;
        units.push(Box::new(FmuUnit { inst }));
    }
    Ok(units)
}

fn block_vrs(u: &dyn CoSimUnit, name: &str) -> Option<Vec<u32>> {
    let b = real_blocks(u.description()).get(name)?.clone();
    Some((b.first_vr..b.first_vr + b.len as u32).collect())
}

/// Run `scene`; returns what was recorded.
pub fn run_scene(scene: &Scene, opts: &RunOptions) -> Result<Record, RunError> {
    let scene = effective_scene(scene, opts)?;
    // A resume continues in the folder of the run it resumes.
    let out = match (&opts.resume, &opts.out_dir) {
        (Some(r), Some(o)) if r != o => {
            return Err(RunError::Io(format!(
                "--resume {} and --out {}: a resume continues in the run's own folder; give one",
                r.display(),
                o.display()
            )))
        }
        (Some(r), _) => r.clone(),
        (None, Some(o)) => o.clone(),
        (None, None) => PathBuf::from(&scene.output.dir),
    };
    std::fs::create_dir_all(&out).map_err(|e| RunError::Io(format!("{}: {e}", out.display())))?;
    // Unpacked FMUs of processes that are gone (a SIGKILL) go first.
    crate::interrupt::sweep_dead_temp();
    // One run per output folder, held until this returns.
    let mut _lock = lock_out(&out).map_err(RunError::Io)?;
    if check_previous_run(&out, opts)? {
        // A fresh start into a previous run's folder: that run is moved aside, never overwritten.
        let aside = move_aside(&out)?;
        eprintln!(
            "hotbed: {} held a previous run; it was moved to {} (nothing is overwritten; \
             `--resume {}` would have continued it)",
            out.display(),
            aside.display(),
            out.display()
        );
        std::fs::create_dir_all(&out)
            .map_err(|e| RunError::Io(format!("{}: {e}", out.display())))?;
        _lock = lock_out(&out).map_err(RunError::Io)?;
    }
    // The bed's settling and fluidising checkpoint at the run's interval too (with
    // --no-checkpoints only when a signal stops them).
    let mut with_interval = scene.clone();
    with_interval.output.checkpoint_interval = if opts.no_checkpoints {
        0.0
    } else {
        opts.interval(&scene)
    };
    let units = make_units(&with_interval, &out, opts.in_process)?;
    run_units(&scene, units, &out, opts)
}

/// What a fresh start or a resume would put at risk in `out`, checked before anything is
/// made: a resume of a folder whose series has no checkpoint to continue from is refused;
/// `Ok(true)` when, with `refuse_overwrite`, a fresh start finds a previous run's series or
/// checkpoints there (the caller moves them aside).
fn check_previous_run(out: &Path, opts: &RunOptions) -> Result<bool, RunError> {
    let series = out.join("series.csv");
    let checkpoints = crate::checkpoint::list(&out.join(crate::checkpoint::DIR));
    if opts.resume.is_some() {
        if series.exists() && checkpoints.is_empty() {
            return Err(no_checkpoint(out));
        }
        return Ok(false);
    }
    Ok(opts.refuse_overwrite && (series.exists() || !checkpoints.is_empty()))
}

/// Rename the folder `out` to the first free `<out>.previous-<N>` beside it, and return that.
fn move_aside(out: &Path) -> Result<PathBuf, RunError> {
    let name = out
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .filter(|n| !n.is_empty() && n != "." && n != "..")
        .ok_or_else(|| {
            RunError::Io(format!(
                "{} holds a previous run: continue it with `--resume {}`, or give another --out",
                out.display(),
                out.display()
            ))
        })?;
    for n in 1..=10_000 {
        let aside = out.with_file_name(format!("{name}.previous-{n}"));
        if !aside.exists() {
            return std::fs::rename(out, &aside)
                .map(|_| aside)
                .map_err(|e| RunError::Io(format!("{}: moving it aside: {e}", out.display())));
        }
    }
    Err(RunError::Io(format!(
        "{}: 10000 previous runs beside it already; remove some",
        out.display()
    )))
}

fn no_checkpoint(out: &Path) -> RunError {
    RunError::Io(format!(
        "{} has a series.csv but no checkpoint to continue it from (none was written, or \
         {}/ is gone): resuming would start over and overwrite the series; move series.csv \
         away (or remove the folder) to run again from t = 0, or give another --out",
        out.display(),
        crate::checkpoint::DIR
    ))
}

/// The scene with the run options applied.
pub fn effective_scene(scene: &Scene, opts: &RunOptions) -> Result<Scene, RunError> {
    let mut scene = scene.clone();
    if let Some(t) = opts.t_end {
        scene.time.t_end = t;
    }
    if let Some(s) = &opts.scheme {
        scene.coupling.scheme = s.clone();
    }
    if let Some(h) = opts.macro_step {
        scene.coupling.macro_step = Some(h);
    }
    // Not written into the scene: the units' GUIDs hash the scene, and a resume may use
    // another interval.
    if let Some(c) = opts.checkpoint_interval {
        if !(c.is_finite() && c >= 0.0) {
            return Err(RunError::Io(format!(
                "--checkpoint-interval {c}: must be a finite number of seconds >= 0"
            )));
        }
    }
    scene
        .validate("(run options)")
        .map_err(|e| RunError::Io(e.to_string()))?;
    Ok(scene)
}

/// Drive already instantiated units through `scene` (named `gas` and `dem` for the
/// Gauss-Seidel orders), writing results into `out`: `series.csv` appended and flushed row by
/// row, checkpoints under `out/checkpoints` (see [`crate::checkpoint`]) every
/// `output.checkpoint_interval` of wall time, on SIGINT/SIGTERM and at the end. With
/// `opts.resume`, the units and the master continue from the newest valid checkpoint in `out`
/// and series.csv is truncated to its time, so the result equals an uninterrupted run.
pub use crate::outdir::{age, lock_out, utc, OutLock, LOCK_FILE};
pub use crate::record::{
    checkpoint_time, cpu_seconds, macro_steps, rows_written_by, Frame, Record, Row,
};
pub use crate::units::hms;

impl From<crate::master::FmuError> for RunError {
    fn from(e: crate::master::FmuError) -> Self {
        RunError::Master(MasterError::from(e))
    }
}
