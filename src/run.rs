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
}

impl RunOptions {
    /// Wall seconds between checkpoints: `--checkpoint-interval`, else the scene's.
    pub fn interval(&self, scene: &Scene) -> f64 {
        self.checkpoint_interval
            .unwrap_or(scene.output.checkpoint_interval)
    }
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
    /// The macro step a resumed run continued from.
    pub resumed_from_step: Option<usize>,
    /// `hotbed run` invocations that made this result (1 + resumes).
    pub invocations: u32,
    /// Checkpoints written by this invocation.
    pub checkpoints_written: usize,
    /// Files that could not be written (each named with why).
    pub write_failures: Vec<String>,
    /// The signal that stopped the run, if one did.
    pub interrupted: Option<String>,
    /// Whether series.csv on disk already holds every row (else it is written from `rows`).
    pub series_on_disk: bool,
    /// Why appending to series.csv failed, if it did (the rows are kept and written again at
    /// the end; [`write_outputs`] lists the file in `write_failures` if that fails too).
    pub series_failure: Option<String>,
    /// Wall time per stage of this invocation's stepping loop (see [`crate::stages`]; through
    /// FMUs only the master's stages are seen).
    pub stages: crate::stages::Times,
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

#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Frame {
    pub t: f64,
    pub porosity: Vec<f64>,
    pub t_gas: Vec<f64>,
    /// Mean particle temperature per cell, heat_source / heat_coeff (NaN where no particles).
    pub t_solid: Vec<f64>,
    /// Interstitial gas velocity at the cell centres, x and z \[m/s\] (empty if not recorded).
    #[serde(default)]
    pub u_x: Vec<f64>,
    #[serde(default)]
    pub u_z: Vec<f64>,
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
    let mut _lock = lock_out(&out)?;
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
        _lock = lock_out(&out)?;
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

/// The file in an output folder that [`lock_out`] locks.
pub const LOCK_FILE: &str = "hotbed.lock";

/// An exclusive lock (flock) on an output folder's [`LOCK_FILE`], held while this lives (and
/// released by the kernel however the process ends). The file keeps the holder's pid, command
/// and start time for whoever is refused.
#[derive(Debug)]
pub struct OutLock {
    _file: Option<std::fs::File>,
}

/// Lock `dir` for one run or campaign; refused, naming the holder, while another holds it.
/// On a filesystem without flock the run goes on unlocked, with a warning.
pub fn lock_out(dir: &Path) -> Result<OutLock, RunError> {
    use std::io::{Read, Seek, Write};
    use std::os::fd::AsRawFd;
    let path = dir.join(LOCK_FILE);
    let io = |e: std::io::Error| RunError::Io(format!("{}: {e}", path.display()));
    let mut f = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(io)?;
    // SAFETY: flock on a descriptor this function owns.
    if unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
        let e = std::io::Error::last_os_error();
        if e.raw_os_error() != Some(libc::EWOULDBLOCK) {
            eprintln!(
                "hotbed: warning: cannot lock {}: {e}; going on without the lock (do not start \
                 a second run into this folder)",
                path.display()
            );
            return Ok(OutLock { _file: None });
        }
        let mut text = String::new();
        let _ = (&mut f).take(2048).read_to_string(&mut text);
        let field = |k: &str| {
            text.lines()
                .find_map(|l| l.strip_prefix(k).map(|v| v.trim().to_string()))
                .map(|v| printable(&v, 300))
        };
        let holder = match (field("pid "), field("command "), field("started ")) {
            (Some(p), c, s) => format!(
                "pid {p}, `{}`, started {}",
                c.unwrap_or_default(),
                s.unwrap_or_else(|| "(unknown)".into())
            ),
            _ => "a process that has not written its details yet".into(),
        };
        return Err(RunError::Io(format!(
            "{} is in use by another hotbed run or campaign ({holder}; lock {}): one at a time \
             per output folder; wait for it to end, or give another --out",
            dir.display(),
            path.display()
        )));
    }
    let cmd: Vec<String> = std::env::args_os()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    let started = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let text = format!(
        "pid {}\ncommand {}\nstarted {}\n",
        std::process::id(),
        printable(&cmd.join(" "), 1000),
        utc(started)
    );
    // The details are for whoever is refused; the lock holds without them (a full disk).
    if let Err(e) = f
        .set_len(0)
        .and_then(|_| f.seek(std::io::SeekFrom::Start(0)))
        .and_then(|_| f.write_all(text.as_bytes()))
        .and_then(|_| f.flush())
    {
        eprintln!("hotbed: warning: {}: {e}", path.display());
    }
    Ok(OutLock { _file: Some(f) })
}

/// `s` with control characters replaced and cut to at most `max` bytes (for messages).
fn printable(s: &str, max: usize) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if out.len() + c.len_utf8() > max {
            out.push_str("...");
            break;
        }
        out.push(if c.is_control() { '?' } else { c });
    }
    out
}

/// Seconds since 1970 as `YYYY-MM-DD hh:mm:ss UTC`.
pub fn utc(secs: u64) -> String {
    let days = (secs / 86400) as i64;
    let rem = secs % 86400;
    // Civil date from days since 1970-01-01 (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC",
        rem / 3600,
        rem / 60 % 60,
        rem % 60
    )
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

/// The rows a run has written by the end of macro step `n`: t = 0, every `every`-th step and
/// the last of `n_steps`.
pub fn rows_written_by(n: usize, n_steps: usize, every: usize) -> Vec<usize> {
    let mut steps: Vec<usize> = (0..=n).step_by(every.max(1)).collect();
    if n == n_steps && steps.last() != Some(&n) {
        steps.push(n);
    }
    steps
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
pub fn run_units(
    scene: &Scene,
    units: Vec<Box<dyn CoSimUnit>>,
    out: &Path,
    opts: &RunOptions,
) -> Result<Record, RunError> {
    let scene = effective_scene(scene, opts)?;
    let out = out.to_path_buf();
    let grid = scene.domain.grid();
    let units = crate::master::timed::Timed::all(units, |u| match u.name() {
        "gas" => Stage::GasUnitStep,
        "dem" => Stage::DemUnitStep,
        _ => Stage::OtherUnitStep,
    });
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
    // Units that share a gas property (viscosity, conductivity, cp) must agree on it.
    crate::shared::check_shared(&mut sys.units).map_err(RunError::Io)?;
    let mut scheme = scheme_from_name(&scene.coupling.scheme, &sys.units, &scene.coupling)?;
    let h = scene.macro_step();
    let n_steps = macro_steps(scene.time.t_end, h);
    let t_end = scene.time.t_end;
    // Time at the end of macro step n: n h; when t_end is not a whole multiple of h the last
    // step is shortened to end at t_end (never a step past the stopTime given to the units).
    // Every other step is exactly h (not a difference of two times, which can differ from h
    // in the last bits and with it the DEM's exponential heat coefficients).
    let shortened = (n_steps as f64 * h - t_end).abs() > 1e-9 * h;
    let time_at = |n: usize| checkpoint_time(n, h, t_end);
    let ck_root = out.join(crate::checkpoint::DIR);
    let mut rec = Record::default();
    let mut probe = Probe::new(&sys, grid, crate::report::nozzle_exit(&scene))?;
    rec.columns = probe.columns();
    let series_path = out.join("series.csv");
    let mut n_first = 0;
    let mut master0 = crate::checkpoint::MasterState::default();
    let mut series = None;
    let series_every = ((scene.output.series_interval / h).round() as usize).max(1);
    if opts.resume.is_some() {
        let has_checkpoints = !crate::checkpoint::list(&ck_root).is_empty();
        let on_disk = match (series_path.exists(), has_checkpoints) {
            (true, false) => return Err(no_checkpoint(&out)),
            (true, true) => Some(Series::read(&series_path, &rec.columns)?),
            (false, true) => {
                return Err(RunError::Io(format!(
                    "{}: missing (a resume needs the series of the run it continues; to start \
                     over, give another --out or remove the folder)",
                    series_path.display()
                )))
            }
            (false, false) => None,
        };
        // A checkpoint is used only if series.csv holds every row written by its step, so a
        // resume never drops rows (it falls back to an older checkpoint, or refuses).
        let rows_ok = |m: &crate::checkpoint::MasterState| -> Result<(), String> {
            let Some(rows) = &on_disk else { return Ok(()) };
            let want = rows_written_by(m.step as usize, n_steps, series_every);
            for (i, &k) in want.iter().enumerate() {
                let tk = time_at(k);
                match rows.get(i) {
                    Some((r, _)) if r.t.to_bits() == tk.to_bits() => {}
                    got => {
                        return Err(format!(
                            "{}: row {} is {}, the run wrote t = {tk} s there by its checkpoint \
                             at step {} (t = {} s): rows are missing (the file was cut, edited \
                             or a write failed); resuming from it would lose them",
                            series_path.display(),
                            i + 1,
                            got.map_or("missing".to_string(), |(r, _)| format!("t = {} s", r.t)),
                            m.step,
                            m.time
                        ))
                    }
                }
            }
            Ok(())
        };
        if let Some((n, master)) = resume_units(&scene, &mut sys, &ck_root, h, &rows_ok)? {
            n_first = n;
            let rows = on_disk.unwrap_or_default();
            let keep = rows_written_by(n, n_steps, series_every).len();
            // (rows_ok made sure series.csv holds them.)
            let end = rows.get(keep - 1).map(|r| r.1).ok_or_else(|| {
                RunError::Io(format!("{}: rows are missing", series_path.display()))
            })?;
            let w = Series::append_at(&series_path, end)?;
            rec.rows = rows.into_iter().take(keep).map(|r| r.0).collect();
            series = Some(w);
            rec.frames = master.frames.clone();
            rec.coupling_iterations = master
                .coupling_iterations
                .iter()
                .map(|&k| k as usize)
                .collect();
            rec.resumed_from_step = Some(n);
            master0 = master;
        }
    } else {
        // A fresh run: checkpoints of an earlier run in this folder are no longer its own.
        let _ = std::fs::remove_dir_all(&ck_root);
    }
    let mut series = match series {
        Some(s) => s,
        None => {
            let first = probe.row(&mut sys, 0.0)?;
            rec.rows.push(first.clone());
            Series::create(&series_path, &rec.columns, &first)
        }
    };
    rec.invocations = master0.invocations + 1;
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
        b.set_position(n_first as u64);
        b.reset_eta();
        b
    };
    let mut progress = Progress::new(
        &opts.quiet,
        particle_count(&mut sys),
        scene.time.dem_substeps as f64 * (h / scene.time.dt_fluid).round(),
        n_first,
        n_steps,
    );
    let mut snapshot_times: Vec<f64> = scene.output.snapshot_times.clone();
    snapshot_times.sort_by(f64::total_cmp);
    // Snapshots a resumed run already has.
    snapshot_times.retain(|&ts| ts > time_at(n_first) + 0.5 * h);
    let checkpoints = !opts.no_checkpoints;
    let interval = opts.interval(&scene);
    let start = std::time::Instant::now();
    let stages0 = crate::stages::Times::now();
    let cpu0 = cpu_seconds();
    let mut last_ck = std::time::Instant::now();
    let _poll = crate::interrupt::PollGuard::new();
    let mut ck = Checkpointer {
        root: ck_root,
        enabled: checkpoints,
        master0: master0.clone(),
        start,
        cpu0,
    };
    if checkpoints && opts.resume.is_none() {
        ck.write(&scene, h, &mut sys, &mut rec, 0);
    }
    for n in n_first..n_steps {
        let t = time_at(n);
        let h_n = if shortened && n + 1 == n_steps {
            t_end - t
        } else {
            h
        };
        match scheme.advance(&mut sys, t, h_n) {
            Ok(r) => rec.coupling_iterations.push(r.iterations),
            Err(e) => {
                bar.abandon();
                rec.wall_seconds = master0.wall_seconds + start.elapsed().as_secs_f64();
                rec.cpu_seconds = master0.cpu_seconds + cpu_seconds() - cpu0;
                rec.series_on_disk = series.ok();
                rec.series_failure = series.failed.clone();
                let _ = write_outputs(&scene, &out, &rec, opts);
                let newest = crate::checkpoint::list(&ck.root)
                    .into_iter()
                    .max()
                    .map(|(k, _)| time_at(k as usize));
                return Err(RunError::Stopped {
                    time: t,
                    out: out.display().to_string(),
                    source: e,
                    resume: match newest {
                        Some(tc) => format!(
                            "resume from the checkpoint at t = {tc} s with `--resume {}`",
                            out.display()
                        ),
                        None => "no checkpoint was written".into(),
                    },
                });
            }
        }
        let t1 = time_at(n + 1);
        rec.steps = n + 1;
        if (n + 1) % series_every == 0 || n + 1 == n_steps {
            let row = probe.row(&mut sys, t1)?;
            crate::stages::time(Stage::Output, || series.push(&row));
            rec.rows.push(row);
        }
        while let Some(&ts) = snapshot_times.first() {
            if t1 + 0.5 * h >= ts {
                rec.frames.push(probe.frame(&mut sys, t1)?);
                snapshot_times.remove(0);
            } else {
                break;
            }
        }
        if let Some(sig) = crate::interrupt::requested() {
            bar.abandon();
            rec.interrupted = Some(crate::interrupt::name(sig).to_string());
            if checkpoints {
                ck.write(&scene, h, &mut sys, &mut rec, n + 1);
            }
            rec.wall_seconds = master0.wall_seconds + start.elapsed().as_secs_f64();
            rec.cpu_seconds = master0.cpu_seconds + cpu_seconds() - cpu0;
            rec.series_on_disk = series.ok();
            rec.series_failure = series.failed.clone();
            let written = write_outputs(&scene, &out, &rec, opts);
            return Err(RunError::Interrupted {
                signal: sig,
                time: t1,
                out: out.display().to_string(),
                outputs: written.err().map(|e| e.to_string()),
            });
        }
        if checkpoints && n + 1 < n_steps && last_ck.elapsed().as_secs_f64() >= interval {
            ck.write(&scene, h, &mut sys, &mut rec, n + 1);
            last_ck = std::time::Instant::now();
        }
        if n % 50 == 0 {
            bar.set_position(n as u64);
            bar.set_message(format!("{t1:.4} s"));
        }
        crate::stages::time(Stage::Output, || progress.tick(n + 1, t1));
    }
    bar.finish_and_clear();
    if checkpoints {
        ck.write(&scene, h, &mut sys, &mut rec, n_steps);
    }
    rec.wall_seconds = master0.wall_seconds + start.elapsed().as_secs_f64();
    rec.cpu_seconds = master0.cpu_seconds + cpu_seconds() - cpu0;
    rec.stages = crate::stages::Times::since(&stages0);
    rec.last = Some(probe.frame(&mut sys, time_at(n_steps))?);
    for u in sys.units.iter_mut() {
        u.terminate()?;
    }
    rec.series_on_disk = series.ok();
    rec.series_failure = series.failed.clone();
    write_outputs(&scene, &out, &rec, opts)?;
    if !rec.write_failures.is_empty() {
        return Err(RunError::Io(format!(
            "the run finished, but some files could not be written: {}",
            rec.write_failures.join("; ")
        )));
    }
    Ok(rec)
}

/// Time at the end of macro step `step` of a run to `t_end` with step `h` (the last step may be
/// shortened to end at `t_end`; see [`macro_steps`]).
pub fn checkpoint_time(step: usize, h: f64, t_end: f64) -> f64 {
    let n = macro_steps(t_end, h);
    if step == n && (n as f64 * h - t_end).abs() > 1e-9 * h {
        t_end
    } else {
        step as f64 * h
    }
}

/// Macro steps of a run to `t_end` with step `h`: whole steps, and one shortened last step
/// when `t_end` is not a whole multiple of `h` (to round-off).
pub fn macro_steps(t_end: f64, h: f64) -> usize {
    let r = t_end / h;
    if (r - r.round()).abs() <= 1e-9 * r.max(1.0) {
        r.round().max(1.0) as usize
    } else {
        r.ceil() as usize
    }
}

/// The particle count a unit reports (`n_particles`, Integer or Real), for progress figures.
fn particle_count(sys: &mut System) -> Option<f64> {
    for u in sys.units.iter_mut() {
        let md = u.description().clone();
        if let Some(vr) = vr_of(&md, "n_particles", BaseType::Integer) {
            let mut v = [0i32];
            if u.get_integer(&[vr], &mut v).is_ok() {
                return Some(v[0] as f64);
            }
        }
        if let Some(vr) = vr_of(&md, "n_particles", BaseType::Real) {
            let mut v = [0.0];
            if u.get_real(&[vr], &mut v).is_ok() {
                return Some(v[0]);
            }
        }
    }
    None
}

/// Load the newest valid checkpoint under `root` into the units and links; returns its macro
/// step and master state, or None when there is no checkpoint at all (the run starts over).
/// Checkpoints that fail a check are named and skipped; if every one fails, that is an error
/// (the folder holds another run, which a fresh start would overwrite).
fn resume_units(
    scene: &Scene,
    sys: &mut System,
    root: &Path,
    h: f64,
    accept: &dyn Fn(&crate::checkpoint::MasterState) -> Result<(), String>,
) -> Result<Option<(usize, crate::checkpoint::MasterState)>, RunError> {
    let names: Vec<String> = sys.units.iter().map(|u| u.name().to_string()).collect();
    let names: Vec<&str> = names.iter().map(|s| s.as_str()).collect();
    let mut all = crate::checkpoint::list(root);
    if all.is_empty() {
        eprintln!(
            "hotbed: no checkpoint in {}: the run starts from t = 0",
            root.display()
        );
        return Ok(None);
    }
    all.sort();
    let mut refused = Vec::new();
    for (_, dir) in all.iter().rev() {
        let tried = crate::checkpoint::read(dir, scene, h, &names)
            .and_then(|l| accept(&l.master).map(|_| l))
            .and_then(|l| crate::checkpoint::restore(sys, &l).map(|_| l));
        match tried {
            Ok(l) => {
                for r in &refused {
                    eprintln!("hotbed: checkpoint refused: {r}");
                }
                eprintln!(
                    "hotbed: resuming from {} (t = {} s)",
                    l.dir.display(),
                    l.master.time
                );
                return Ok(Some((l.master.step as usize, l.master)));
            }
            Err(e) => refused.push(e),
        }
    }
    Err(RunError::Io(format!(
        "no usable checkpoint in {}: {}; nothing was changed: restore what is missing to \
         continue this run, or start over in another --out",
        root.display(),
        refused.join("; ")
    )))
}

/// Writes checkpoints for the run loop; a failure is reported and counted, and the run goes on.
struct Checkpointer {
    root: PathBuf,
    enabled: bool,
    master0: crate::checkpoint::MasterState,
    start: std::time::Instant,
    cpu0: f64,
}

impl Checkpointer {
    fn write(&mut self, scene: &Scene, h: f64, sys: &mut System, rec: &mut Record, step: usize) {
        if self.enabled {
            crate::stages::time(Stage::Checkpoint, || {
                self.write_now(scene, h, sys, rec, step)
            });
        }
    }

    fn write_now(
        &mut self,
        scene: &Scene,
        h: f64,
        sys: &mut System,
        rec: &mut Record,
        step: usize,
    ) {
        let states = crate::checkpoint::unit_states(sys);
        let result = states.map_err(|e| e.to_string()).and_then(|units| {
            let master = crate::checkpoint::MasterState {
                step: step as u64,
                time: checkpoint_time(step, h, scene.time.t_end),
                links: crate::checkpoint::link_states(&sys.links),
                frames: rec.frames.clone(),
                coupling_iterations: rec.coupling_iterations.iter().map(|&k| k as u32).collect(),
                wall_seconds: self.master0.wall_seconds + self.start.elapsed().as_secs_f64(),
                cpu_seconds: self.master0.cpu_seconds + cpu_seconds() - self.cpu0,
                invocations: rec.invocations,
            };
            crate::checkpoint::write(&self.root, scene, h, &units, &master)
        });
        match result {
            Ok(_) => rec.checkpoints_written += 1,
            Err(e) => {
                eprintln!("hotbed: warning: checkpoint at step {step} not written: {e}");
                rec.write_failures
                    .push(format!("checkpoint at step {step}: {e}"));
            }
        }
    }
}

/// `series.csv`, appended and flushed row by row. A write failure is reported once; the rows
/// stay in the record and the whole file is written again at the end.
struct Series {
    path: PathBuf,
    w: Option<std::io::BufWriter<std::fs::File>>,
    failed: Option<String>,
}

fn csv_line(r: &Row) -> String {
    let mut s = format!("{}", r.t);
    for v in &r.values {
        s.push_str(&format!(",{v}"));
    }
    s.push('\n');
    s
}

fn csv_header(columns: &[String]) -> String {
    let mut s = String::from("t");
    for c in columns {
        s.push(',');
        s.push_str(c);
    }
    s.push('\n');
    s
}

impl Series {
    fn create(path: &Path, columns: &[String], first: &Row) -> Series {
        let mut s = Series {
            path: path.to_path_buf(),
            w: None,
            failed: None,
        };
        match std::fs::File::create(path) {
            Ok(f) => {
                s.w = Some(std::io::BufWriter::new(f));
                s.write(&csv_header(columns));
                s.write(&csv_line(first));
            }
            Err(e) => s.fail(e),
        }
        s
    }

    /// The rows of an existing series, each with the byte offset of its line's end, up to
    /// the first line that is not a whole row of these columns (a half-written last line). The
    /// header must match. Nothing is changed.
    fn read(path: &Path, columns: &[String]) -> Result<Vec<(Row, u64)>, RunError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            RunError::Io(format!(
                "{}: {e} (a resume needs the series of the run it continues)",
                path.display()
            ))
        })?;
        let header = csv_header(columns);
        if !text.starts_with(&header) {
            return Err(RunError::Io(format!(
                "{}: its header is not this run's columns (another scene?)",
                path.display()
            )));
        }
        let mut end = header.len();
        let mut rows = Vec::new();
        for line in text[header.len()..].split_inclusive('\n') {
            if !line.ends_with('\n') {
                break;
            }
            let mut it = line.trim_end().split(',').map(|v| v.parse::<f64>());
            let Some(Ok(rt)) = it.next() else { break };
            let values: Result<Vec<f64>, _> = it.collect();
            match values {
                Ok(values) if values.len() == columns.len() => {
                    end += line.len();
                    rows.push((Row { t: rt, values }, end as u64));
                }
                _ => break,
            }
        }
        Ok(rows)
    }

    /// Open an existing series for a resume: cut after byte `keep` (the end of the last row
    /// the checkpoint has; later rows are written again) and append.
    fn append_at(path: &Path, keep: u64) -> Result<Series, RunError> {
        let io = |e: std::io::Error| RunError::Io(format!("{}: {e}", path.display()));
        let f = std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .map_err(io)?;
        f.set_len(keep).map_err(io)?;
        let mut f = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(io)?;
        std::io::Seek::seek(&mut f, std::io::SeekFrom::End(0)).map_err(io)?;
        Ok(Series {
            path: path.to_path_buf(),
            w: Some(std::io::BufWriter::new(f)),
            failed: None,
        })
    }

    fn fail(&mut self, e: std::io::Error) {
        let msg = format!("{}: {e}", self.path.display());
        eprintln!("hotbed: warning: {msg} (rows are kept and written again at the end)");
        self.failed = Some(msg);
        self.w = None;
    }

    fn write(&mut self, line: &str) {
        use std::io::Write;
        if let Some(w) = self.w.as_mut() {
            if let Err(e) = w.write_all(line.as_bytes()).and_then(|_| w.flush()) {
                self.fail(e);
            }
        }
    }

    fn push(&mut self, r: &Row) {
        self.write(&csv_line(r));
    }

    /// Whether every row reached the file.
    fn ok(&self) -> bool {
        self.failed.is_none() && self.w.is_some()
    }
}

/// Progress for a person: on a terminal the bar does it; otherwise (a log file, a background
/// run) one line every 30 s with the time, the macro step, particle-steps/s and the ETA.
struct Progress {
    on: bool,
    particles: f64,
    dem_steps_per_macro: f64,
    n_first: usize,
    n_steps: usize,
    start: std::time::Instant,
    last: std::time::Instant,
}

impl Progress {
    const EVERY_S: f64 = 30.0;
    fn new(
        quiet: &bool,
        particles: Option<f64>,
        dem_steps_per_macro: f64,
        n_first: usize,
        n_steps: usize,
    ) -> Progress {
        use std::io::IsTerminal;
        Progress {
            on: !*quiet && !std::io::stdout().is_terminal(),
            particles: particles.unwrap_or(0.0),
            dem_steps_per_macro,
            n_first,
            n_steps,
            start: std::time::Instant::now(),
            last: std::time::Instant::now(),
        }
    }
    fn tick(&mut self, n: usize, t: f64) {
        if !self.on || self.last.elapsed().as_secs_f64() < Self::EVERY_S {
            return;
        }
        self.last = std::time::Instant::now();
        let el = self.start.elapsed().as_secs_f64();
        let done = (n - self.n_first) as f64;
        let rate = done / el.max(1e-9);
        let eta = (self.n_steps - n) as f64 / rate.max(1e-300);
        println!(
            "progress: t = {t:.5} s, macro step {n}/{}, {:.3e} particle-steps/s, elapsed {}, ETA {}",
            self.n_steps,
            rate * self.dem_steps_per_macro * self.particles,
            hms(el),
            hms(eta)
        );
    }
}

/// Seconds as h:mm:ss.
pub use crate::units::hms;

/// How long ago `p` was last written, as H:MM:SS (0:00:00 if that cannot be told).
pub fn age(p: &std::path::Path) -> String {
    let secs = std::fs::metadata(p)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .map_or(0.0, |d| d.as_secs_f64());
    hms(secs)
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
    u_x: Option<(usize, Vec<u32>)>,
    u_z: Option<(usize, Vec<u32>)>,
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
            u_x: find("u_gas_x"),
            u_z: find("u_gas_z"),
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
            u_x: Self::read(sys, &self.u_x)?,
            u_z: Self::read(sys, &self.u_z)?,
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

/// Write series.csv (unless it is already on disk row by row), summary.json and the plots.
/// Each file that fails is named, and the others are still written.
pub fn write_outputs(
    scene: &Scene,
    out: &Path,
    rec: &Record,
    opts: &RunOptions,
) -> Result<(), RunError> {
    // Every file is written to a temporary name beside it and renamed (a reader sees the old
    // file or the whole new one, never half of one); summary.json goes last and lists every
    // file that could not be written.
    let mut failed = Vec::new();
    if !rec.series_on_disk {
        let mut csv = csv_header(&rec.columns);
        for r in &rec.rows {
            csv.push_str(&csv_line(r));
        }
        let f = out.join("series.csv");
        if let Err(e) = crate::report::write_atomic(&f, csv.as_bytes()) {
            failed.push(match &rec.series_failure {
                Some(first) => format!("{e} (appending had failed: {first})"),
                None => e,
            });
        }
    }
    if !opts.no_output {
        if let Err(e) = crate::report::plots(scene, rec, out) {
            failed.push(e);
        }
    }
    let mut write_failures = rec.write_failures.clone();
    write_failures.extend(failed.iter().cloned());
    let mut summary = crate::report::summary(scene, rec);
    summary["run"] = serde_json::json!({
        "macro_steps_done": rec.steps,
        "macro_steps_planned": macro_steps(scene.time.t_end, scene.macro_step()),
        "resumed_from_step": rec.resumed_from_step,
        "invocations": rec.invocations,
        "checkpoints_written": rec.checkpoints_written,
        "interrupted_by": rec.interrupted,
        "write_failures": write_failures,
        "cpu_seconds": rec.cpu_seconds,
    });
    summary["stages"] = rec
        .stages
        .entries()
        .into_iter()
        .map(|(name, sec, calls)| {
            (
                name.to_string(),
                serde_json::json!({"seconds": sec, "calls": calls}),
            )
        })
        .collect::<serde_json::Map<_, _>>()
        .into();
    if let Some(r) = crate::export::preparation_report(scene) {
        summary["preparation"] = serde_json::json!({
            "criterion": r.criterion,
            "time_s": r.time_s,
            "wall_seconds": r.wall_seconds,
            "bed_height_m": r.bed_height_m,
            "bed_porosity": r.bed_porosity,
            "pressure_drop_pa": r.pressure_drop_pa,
            "bed_weight_pa": r.weight_pa,
            "pressure_drop_over_weight": r.pressure_drop_pa / r.weight_pa,
            "ergun_pa": r.ergun_pa,
            "u_bg_m_s": r.u_bg,
            "u_mf_wen_yu_m_s": r.u_mf_wen_yu,
        });
    }
    let f = out.join("summary.json");
    let text = serde_json::to_string_pretty(&summary).unwrap_or_default();
    if let Err(e) = crate::report::write_atomic(&f, text.as_bytes()) {
        failed.push(e);
    }
    if failed.is_empty() {
        Ok(())
    } else {
        Err(RunError::Io(format!(
            "could not write: {}",
            failed.join("; ")
        )))
    }
}

impl From<crate::master::FmuError> for RunError {
    fn from(e: crate::master::FmuError) -> Self {
        RunError::Master(MasterError::from(e))
    }
}
