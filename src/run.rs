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
use crate::master::schemes::scheme_from_name;
use crate::master::unit::{real_blocks, vr_of, CoSimUnit, FmuUnit};
use crate::master::{FmuInstance, MasterError};
use crate::scene::Scene;
use modeldescription::BaseType;
use std::path::{Path, PathBuf};
use std::sync::Arc;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Master(#[from] MasterError),
    #[error(transparent)]
    Export(#[from] crate::export::ExportError),
    #[error("{0}")]
    Io(String),
    #[error("the run stopped at t = {time} s: {source}; results so far are in {out}, resumable states in {out}/resume")]
    Stopped {
        time: f64,
        out: String,
        source: MasterError,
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
    /// Resume from the states a stopped run left (`<out>/resume`).
    pub resume: Option<PathBuf>,
    /// Skip the checkpoints (serialised states every n/20 steps) that make a failed run resumable.
    pub no_checkpoints: bool,
}

/// One row of the time series.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct Row {
    pub t: f64,
    pub values: Vec<f64>,
}

/// Everything a run recorded.
#[derive(Clone, Debug, Default)]
pub struct Record {
    pub columns: Vec<String>,
    pub rows: Vec<Row>,
    /// Field snapshots at the scene's snapshot times: (t, porosity, T_gas, T_solid).
    pub frames: Vec<Frame>,
    /// Last exchanged fields at the end of the run.
    pub last: Option<Frame>,
    pub coupling_iterations: Vec<usize>,
    /// Wall and CPU (user + system, all threads) time of the stepping loop \[s\].
    pub wall_seconds: f64,
    pub cpu_seconds: f64,
    pub steps: usize,
}

/// CPU time (user + system) of this process so far \[s\], from /proc/self/stat (0 elsewhere).
pub fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // The fields after the command name (in parentheses, which may hold spaces).
    let rest = stat.rsplit_once(')').map(|x| x.1).unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks = |i: usize| f.get(i).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // utime and stime: fields 14 and 15 of the line, 12 and 13 after the name; 100 ticks/s.
    (ticks(11) + ticks(12)) / 100.0
}

#[derive(Clone, Debug, Default)]
pub struct Frame {
    pub t: f64,
    pub porosity: Vec<f64>,
    pub t_gas: Vec<f64>,
    /// Mean particle temperature per cell, heat_source / heat_coeff (NaN where no particles).
    pub t_solid: Vec<f64>,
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
    let io = |e: std::io::Error| RunError::Io(format!("{}: {e}", out.display()));
    let gas_res = unit_resources(scene, "gas")?;
    let dem_res = unit_resources(scene, "dem")?;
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
    let out = opts
        .out_dir
        .clone()
        .unwrap_or_else(|| PathBuf::from(&scene.output.dir));
    std::fs::create_dir_all(&out).map_err(|e| RunError::Io(format!("{}: {e}", out.display())))?;
    let units = make_units(&scene, &out, opts.in_process)?;
    run_units(&scene, units, &out, opts)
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
    scene
        .validate("(run options)")
        .map_err(|e| RunError::Io(e.to_string()))?;
    Ok(scene)
}

/// Drive already instantiated units through `scene` (named `gas` and `dem` for the
/// Gauss-Seidel orders), writing results into `out`. With `opts.resume`, each unit first
/// loads `<resume>/<name>.state` and the run continues from the time in `<resume>/time.txt`.
pub fn run_units(
    scene: &Scene,
    units: Vec<Box<dyn CoSimUnit>>,
    out: &Path,
    opts: &RunOptions,
) -> Result<Record, RunError> {
    let scene = effective_scene(scene, opts)?;
    let out = out.to_path_buf();
    let grid = scene.domain.grid();
    let mut sys = System {
        links: Connections::by_name(&units)?,
        units,
    };
    // Parameters: the output folder and snapshot intervals go to both units.
    let vtk_dir = out.join("vtk");
    for u in sys.units.iter_mut() {
        let md = u.description().clone();
        if !opts.no_output {
            if let Some(vr) = vr_of(&md, "output_dir", BaseType::String) {
                u.set_string(vr, &vtk_dir.display().to_string())?;
            }
            if let Some(vr) = vr_of(&md, "vtk_interval", BaseType::Real) {
                u.set_real(&[vr], &[scene.output.vtk_interval])?;
            }
        }
    }
    for u in sys.units.iter_mut() {
        u.setup(0.0, Some(scene.time.t_end))?;
        u.enter_init()?;
        u.exit_init()?;
    }
    let mut scheme = scheme_from_name(&scene.coupling.scheme, &sys.units, &scene.coupling)?;
    let h = scene.macro_step();
    let n_steps = (scene.time.t_end / h).round() as usize;
    let mut n_first = 0;
    if let Some(dir) = &opts.resume {
        let io = |e: std::io::Error| RunError::Io(format!("{}: {e}", dir.display()));
        let t0: f64 = std::fs::read_to_string(dir.join("time.txt"))
            .map_err(io)?
            .trim()
            .parse()
            .map_err(|_| RunError::Io(format!("{}: bad time", dir.join("time.txt").display())))?;
        for u in sys.units.iter_mut() {
            let f = dir.join(format!("{}.state", u.name()));
            let bytes = std::fs::read(&f).map_err(io)?;
            u.deserialize(&bytes).map_err(MasterError::from)?;
        }
        n_first = (t0 / h).round() as usize;
    }
    let mut rec = Record::default();
    let mut probe = Probe::new(&sys, grid, crate::report::nozzle_exit(&scene))?;
    rec.columns = probe.columns();
    let bar = if opts.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(n_steps as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:40} {pos}/{len} steps, t = {msg} (ETA {eta})",
            )
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    };
    let series_every = ((scene.output.series_interval / h).round() as usize).max(1);
    let mut snapshot_times: Vec<f64> = scene.output.snapshot_times.clone();
    snapshot_times.sort_by(f64::total_cmp);
    let start = std::time::Instant::now();
    let cpu0 = cpu_seconds();
    rec.rows.push(probe.row(&mut sys, n_first as f64 * h)?);
    let mut checkpoint: Option<(usize, Vec<Vec<u8>>)> = None;
    let checkpoint_every = (n_steps / 20).max(1);
    for n in n_first..n_steps {
        let t = n as f64 * h;
        if !opts.no_checkpoints && (n % checkpoint_every == 0 || n == n_first) {
            // The last good state of every unit, for a resume after a failure.
            checkpoint = Some((
                n,
                sys.units
                    .iter_mut()
                    .map(|u| u.serialize())
                    .collect::<Result<_, _>>()
                    .map_err(MasterError::from)?,
            ));
        }
        match scheme.advance(&mut sys, t, h) {
            Ok(r) => rec.coupling_iterations.push(r.iterations),
            Err(e) => {
                bar.abandon();
                rec.wall_seconds = start.elapsed().as_secs_f64();
                let _ = write_outputs(&scene, &out, &rec, opts);
                let resume = out.join("resume");
                let _ = std::fs::create_dir_all(&resume);
                if let Some((n0, states)) = &checkpoint {
                    for (u, s) in sys.units.iter().zip(states) {
                        let _ = std::fs::write(resume.join(format!("{}.state", u.name())), s);
                    }
                    let t0 = *n0 as f64 * h;
                    let _ = std::fs::write(resume.join("time.txt"), format!("{t0:e}\n"));
                }
                return Err(RunError::Stopped {
                    time: t,
                    out: out.display().to_string(),
                    source: e,
                });
            }
        }
        let t1 = (n + 1) as f64 * h;
        rec.steps = n + 1;
        if (n + 1) % series_every == 0 || n + 1 == n_steps {
            rec.rows.push(probe.row(&mut sys, t1)?);
        }
        while let Some(&ts) = snapshot_times.first() {
            if t1 + 0.5 * h >= ts {
                rec.frames.push(probe.frame(&mut sys, t1)?);
                snapshot_times.remove(0);
            } else {
                break;
            }
        }
        if n % 50 == 0 {
            bar.set_position(n as u64);
            bar.set_message(format!("{t1:.4} s"));
        }
    }
    bar.finish_and_clear();
    rec.wall_seconds = start.elapsed().as_secs_f64();
    rec.cpu_seconds = cpu_seconds() - cpu0;
    rec.last = Some(probe.frame(&mut sys, n_steps as f64 * h)?);
    for u in sys.units.iter_mut() {
        u.terminate()?;
    }
    write_outputs(&scene, &out, &rec, opts)?;
    Ok(rec)
}

/// Reads the scalars and fields the run records.
struct Probe {
    grid: Grid,
    nozzle: [f64; 2],
    scalars: Vec<(usize, String, u32)>,
    porosity: Option<(usize, Vec<u32>)>,
    t_gas: Option<(usize, Vec<u32>)>,
    heat_source: Option<(usize, Vec<u32>)>,
    heat_coeff: Option<(usize, Vec<u32>)>,
}

impl Probe {
    fn new(sys: &System, grid: Grid, nozzle: [f64; 2]) -> Result<Probe, RunError> {
        let mut scalars = Vec::new();
        for (ui, u) in sys.units.iter().enumerate() {
            for (name, b) in real_blocks(u.description()) {
                if b.len == 1 && b.causality == modeldescription::Causality::Output {
                    scalars.push((ui, format!("{}.{}", u.name(), name), b.first_vr));
                }
            }
        }
        let find = |name: &str| {
            sys.units.iter().enumerate().find_map(|(ui, u)| {
                let b = real_blocks(u.description()).get(name)?.clone();
                (b.causality == modeldescription::Causality::Output)
                    .then(|| (ui, block_vrs(u.as_ref(), name).unwrap_or_default()))
            })
        };
        Ok(Probe {
            grid,
            nozzle,
            scalars,
            porosity: find("porosity"),
            t_gas: find("T_gas"),
            heat_source: find("heat_source"),
            heat_coeff: find("heat_coeff"),
        })
    }
    fn columns(&self) -> Vec<String> {
        let mut c: Vec<String> = self.scalars.iter().map(|s| s.1.clone()).collect();
        c.extend(crate::report::BUBBLE_COLUMNS.iter().map(|s| s.to_string()));
        c
    }
    fn read(sys: &mut System, what: &Option<(usize, Vec<u32>)>) -> Result<Vec<f64>, RunError> {
        match what {
            Some((u, vrs)) => {
                let mut v = vec![0.0; vrs.len()];
                sys.units[*u]
                    .get_real(vrs, &mut v)
                    .map_err(MasterError::from)?;
                Ok(v)
            }
            None => Ok(Vec::new()),
        }
    }
    fn frame(&self, sys: &mut System, t: f64) -> Result<Frame, RunError> {
        let porosity = Self::read(sys, &self.porosity)?;
        let t_gas = Self::read(sys, &self.t_gas)?;
        let hs = Self::read(sys, &self.heat_source)?;
        let hc = Self::read(sys, &self.heat_coeff)?;
        let t_solid = hs
            .iter()
            .zip(&hc)
            .map(|(s, c)| if *c > 0.0 { s / c } else { f64::NAN })
            .collect();
        Ok(Frame {
            t,
            porosity,
            t_gas,
            t_solid,
        })
    }
    fn row(&mut self, sys: &mut System, t: f64) -> Result<Row, RunError> {
        let mut values = Vec::with_capacity(self.scalars.len() + 8);
        for (u, _, vr) in &self.scalars {
            let mut v = [0.0];
            sys.units[*u]
                .get_real(&[*vr], &mut v)
                .map_err(MasterError::from)?;
            values.push(v[0]);
        }
        let f = self.frame(sys, t)?;
        values.extend(crate::report::bubble_values(
            &self.grid,
            &f.porosity,
            &f.t_gas,
            self.nozzle,
        ));
        Ok(Row { t, values })
    }
}

/// Write series.csv, plots and summary.json for what was recorded.
pub fn write_outputs(
    scene: &Scene,
    out: &Path,
    rec: &Record,
    opts: &RunOptions,
) -> Result<(), RunError> {
    let io = |e: std::io::Error| RunError::Io(format!("{}: {e}", out.display()));
    let mut csv = String::from("t");
    for c in &rec.columns {
        csv.push(',');
        csv.push_str(c);
    }
    csv.push('\n');
    for r in &rec.rows {
        csv.push_str(&format!("{}", r.t));
        for v in &r.values {
            csv.push_str(&format!(",{v}"));
        }
        csv.push('\n');
    }
    std::fs::write(out.join("series.csv"), csv).map_err(io)?;
    let summary = crate::report::summary(scene, rec);
    std::fs::write(
        out.join("summary.json"),
        serde_json::to_string_pretty(&summary).unwrap_or_default(),
    )
    .map_err(io)?;
    if !opts.no_output {
        crate::report::plots(scene, rec, out).map_err(RunError::Io)?;
    }
    Ok(())
}

impl From<crate::master::FmuError> for RunError {
    fn from(e: crate::master::FmuError) -> Self {
        RunError::Master(MasterError::from(e))
    }
}
