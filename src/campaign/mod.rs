//! `hotbed campaign`: many runs, one after another, that survive being stopped. Each run has
//! its own folder under the campaign folder; a finished run (its summary says every planned
//! macro step ran) is skipped, a stopped or killed one resumes from its newest checkpoint, and a
//! new one starts. The same command started again continues where the campaign stopped, in this
//! session or a later one. `campaign.json` in the campaign folder lists every run's state and
//! `plan/` its runs and their scenes ([`plan`]), so the folder alone names the campaign
//! (`hotbed campaign DIR --status`, `--task N`). With `--slurm` the campaign is written as SLURM
//! jobs instead of run ([`slurm`]); `--task N` runs its run N only, as an array task does.

pub mod plan;
pub mod slurm;

use crate::run::{RunError, RunOptions};
use crate::scene::Scene;
use serde::Serialize;
use std::path::{Path, PathBuf};

/// One run of a campaign.
#[derive(Clone, Debug)]
pub struct CampaignRun {
    pub name: String,
    pub scene: Scene,
}

/// The seed's Table 4 matrix: one Scene B preset per (size, flux, fill height, injection
/// temperature), in the order given. A fill height other than the presets' 0.3 m is the
/// fill-height sensitivity (run names end in `_h<fill>`).
pub fn table4(
    sizes: &[u32],
    fluxes: &[f64],
    temperatures: &[u32],
    fills: &[f64],
    seeds: &[u64],
) -> Result<Vec<CampaignRun>, String> {
    let mut runs = Vec::new();
    for &d in sizes {
        for &f in fluxes {
            for &h in fills {
                // A bed's runs one after another: its prepared bed is made once, then cached.
                for &seed in seeds {
                    for &t in temperatures {
                        let scene = crate::presets::scene_b_bed(d, t, f, h, seed)?;
                        runs.push(CampaignRun {
                            name: scene.name.clone(),
                            scene,
                        });
                    }
                }
            }
        }
    }
    Ok(runs)
}

/// Scene files, each one run named after its scene.
pub fn from_files(files: &[PathBuf]) -> Result<Vec<CampaignRun>, String> {
    files
        .iter()
        .map(|f| {
            let scene = Scene::load(f).map_err(|e| e.to_string())?;
            Ok(CampaignRun {
                name: scene.name.clone(),
                scene,
            })
        })
        .collect()
}

#[derive(Clone, Debug, Default)]
pub struct CampaignOptions {
    pub out: PathBuf,
    /// Overrides each scene's end time \[s\].
    pub t_end: Option<f64>,
    pub in_process: bool,
    pub checkpoint_interval: Option<f64>,
    pub quiet: bool,
    /// Run only this run (1-based), without the campaign's lock: a SLURM array task.
    pub task: Option<usize>,
    /// With `task`: make that run's bed (the bed cache) and run nothing else.
    pub bed_only: bool,
}

/// The modes of `hotbed campaign` that go together: `--status`, `--slurm` and `--task` one at a
/// time, `--bed-only` with `--task` only.
pub fn check_modes(opts: &CampaignOptions, status: bool, slurm: bool) -> Result<(), String> {
    let modes: Vec<&str> = [
        (status, "--status"),
        (slurm, "--slurm"),
        (opts.task.is_some(), "--task"),
    ]
    .iter()
    .filter(|m| m.0)
    .map(|m| m.1)
    .collect();
    if modes.len() > 1 {
        return Err(format!(
            "campaign: {} do not go together: give one",
            modes.join(" and ")
        ));
    }
    if opts.bed_only && opts.task.is_none() {
        return Err("campaign --bed-only: give the run whose bed to make with --task N".into());
    }
    Ok(())
}

/// State of one run, as campaign.json lists it.
#[derive(Clone, Debug, Serialize)]
pub struct RunState {
    pub name: String,
    /// "finished", "skipped (finished before)", "failed", "stopped", "pending".
    pub state: String,
    pub macro_steps_done: u64,
    pub macro_steps_planned: u64,
    pub wall_seconds: f64,
    pub message: Option<String>,
}

/// Whether the run in `dir` has finished: its summary says every planned step ran and no
/// signal stopped it. Returns (steps done, steps planned, wall seconds).
pub fn finished(dir: &Path) -> Option<(u64, u64, f64)> {
    let text = std::fs::read_to_string(dir.join("summary.json")).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    let run = v.get("run")?;
    let done = run.get("macro_steps_done")?.as_u64()?;
    let planned = run.get("macro_steps_planned")?.as_u64()?;
    let clean = run.get("interrupted_by").is_none_or(|x| x.is_null())
        && run
            .get("write_failures")
            .and_then(|w| w.as_array())
            .is_none_or(|w| w.is_empty());
    let wall = v
        .get("wall_seconds")
        .and_then(|w| w.as_f64())
        .unwrap_or(0.0);
    (clean && done == planned && planned > 0).then_some((done, planned, wall))
}

/// Particle-macro-steps of a run: the unit of work for the campaign's ETA.
fn work(scene: &Scene) -> f64 {
    let p = &scene.particles;
    let v = std::f64::consts::PI / 6.0 * p.diameter.powi(3);
    let n = match &p.bed {
        crate::scene::Bed::Fill { height, .. } => {
            (1.0 - crate::dem::bed::FILL_POROSITY) * scene.domain.lx * scene.domain.ly * height / v
        }
        crate::scene::Bed::CubicLattice { count, .. } => (count[0] * count[1] * count[2]) as f64,
        crate::scene::Bed::File { .. } => 1.0,
    };
    n * scene.time.t_end / scene.macro_step()
}

/// The scene a campaign runs for `r`: its own, with `--t-end` where given.
fn scene_of(r: &CampaignRun, opts: &CampaignOptions) -> Scene {
    let mut s = r.scene.clone();
    if let Some(t) = opts.t_end {
        s.time.t_end = t;
    }
    s
}

/// Where each run of the campaign stands, one line each and a count of each state last,
/// without running anything and from the files on disk alone (so whether the runs went through
/// SLURM or not): finished; running (its folder's lock is held on this host) or in progress
/// (stopped, or running on another host), with its newest checkpoint; or pending with its
/// bed's stage in the bed cache.
pub fn status(runs: &[CampaignRun], opts: &CampaignOptions) -> Vec<String> {
    if let Err(e) = check_names(runs) {
        return vec![format!("campaign: {e}")];
    }
    let mut counts = [0usize; 4];
    let mut lines: Vec<String> = runs
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let scene = scene_of(r, opts);
            let dir = opts.out.join(&r.name);
            let planned = crate::record::macro_steps(scene.time.t_end, scene.macro_step());
            let holder = lock_holder(&dir);
            let running = holder
                .map(|p| format!("running (pid {p} on this host), "))
                .unwrap_or_default();
            let what = if let Some((done, _, wall)) = finished(&dir) {
                counts[0] += 1;
                format!(
                    "finished, {done} macro steps in {}",
                    crate::units::hms(wall)
                )
            } else if let Some((step, at)) =
                crate::checkpoint::list(&dir.join(crate::checkpoint::DIR))
                    .into_iter()
                    .max()
            {
                counts[if holder.is_some() { 1 } else { 2 }] += 1;
                format!(
                    "{}checkpoint at macro step {step} of {planned} (t = {:.4} s of \
                     {} s, written {} ago)",
                    if holder.is_some() {
                        running
                    } else {
                        "in progress, ".into()
                    },
                    step as f64 * scene.macro_step(),
                    scene.time.t_end,
                    crate::outdir::age(&at)
                )
            } else if holder.is_some() {
                counts[1] += 1;
                format!(
                    "{running}no checkpoint yet; {}",
                    crate::export::bed_status(&scene)
                )
            } else {
                counts[3] += 1;
                format!("pending; {}", crate::export::bed_status(&scene))
            };
            format!("campaign: {}/{} {}: {what}", k + 1, runs.len(), r.name)
        })
        .collect();
    lines.push(format!(
        "campaign: {} runs: {} finished, {} running, {} in progress (stopped, or running on \
         another host), {} pending",
        runs.len(),
        counts[0],
        counts[1],
        counts[2],
        counts[3]
    ));
    lines
}

/// The pid holding the flock on `dir`'s run lock ([`crate::outdir::LOCK_FILE`]), read from
/// /proc/locks without touching the lock (a probe that took it could refuse a run starting that
/// instant). None when nobody on this host holds it, or /proc/locks is not there.
pub fn lock_holder(dir: &Path) -> Option<u32> {
    use std::io::Read;
    use std::os::unix::fs::MetadataExt;
    let m = std::fs::metadata(dir.join(crate::outdir::LOCK_FILE)).ok()?;
    let (dev, ino) = (m.dev(), m.ino());
    let major = ((dev >> 8) & 0xfff) | ((dev >> 32) & !0xfff);
    let minor = (dev & 0xff) | ((dev >> 12) & !0xff);
    let mut text = String::new();
    std::fs::File::open("/proc/locks")
        .ok()?
        .take(16 << 20)
        .read_to_string(&mut text)
        .ok()?;
    text.lines().find_map(|l| {
        // `1: FLOCK  ADVISORY  WRITE 1234 08:01:5678 0 EOF`; a waiter's line starts `1: ->`.
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.len() < 6 || f[1] != "FLOCK" {
            return None;
        }
        let mut id = f[5].split(':');
        let (ma, mi, i) = (id.next()?, id.next()?, id.next()?);
        let same = u64::from_str_radix(ma, 16).ok()? == major
            && u64::from_str_radix(mi, 16).ok()? == minor
            && i.parse::<u64>().ok()? == ino;
        same.then(|| f[4].parse().ok()).flatten()
    })
}

/// Names a run may not have: the campaign's own files in its folder.
const RESERVED: [&str; 5] = [
    "campaign.json",
    "campaign.json.tmp",
    crate::outdir::LOCK_FILE,
    plan::DIR,
    slurm::DIR,
];

/// Every run's name is one path component (its folder stays inside the campaign folder) and
/// no two runs share a name (they would share a folder). Errors name the run(s).
pub fn check_names(runs: &[CampaignRun]) -> Result<(), String> {
    let mut seen = std::collections::BTreeMap::new();
    for (k, r) in runs.iter().enumerate() {
        let n = &r.name;
        let why = if n.is_empty() {
            Some("is empty")
        } else if n == "." || n == ".." {
            Some("is not a folder name")
        } else if n.contains('/') || n.contains('\\') {
            Some("holds a path separator")
        } else if n.chars().any(|c| c.is_control()) {
            Some("holds a control character")
        } else if RESERVED.contains(&n.as_str()) {
            Some("is a file of the campaign itself")
        } else {
            None
        };
        if let Some(why) = why {
            return Err(format!(
                "campaign run {} of {}: its name {:?} {why}: a run's name (its scene's `name`) \
                 must be one folder name inside the campaign folder",
                k + 1,
                runs.len(),
                n.chars().take(200).collect::<String>()
            ));
        }
        if let Some(first) = seen.insert(n.clone(), k) {
            return Err(format!(
                "campaign runs {} and {} are both named `{n}`: each run needs its own name (its \
                 folder under the campaign folder); rename one scene",
                first + 1,
                k + 1
            ));
        }
    }
    Ok(())
}

/// Run (or continue) the campaign. A run that fails is recorded and the campaign goes on; a
/// signal stops the campaign at once (the run in progress keeps its final checkpoint). The
/// campaign folder is locked for the whole campaign ([`crate::outdir::lock_out`]).
pub fn run(runs: &[CampaignRun], opts: &CampaignOptions) -> Result<Vec<RunState>, RunError> {
    check_names(runs).map_err(RunError::Io)?;
    if let Some(k) = opts.task {
        return run_task(runs, opts, k).map(|s| vec![s]);
    }
    std::fs::create_dir_all(&opts.out)
        .map_err(|e| RunError::Io(format!("{}: {e}", opts.out.display())))?;
    crate::interrupt::sweep_dead_temp();
    let _lock = crate::outdir::lock_out(&opts.out).map_err(RunError::Io)?;
    // Every run needs both unit libraries: look before the first bed is prepared (minutes),
    // not when each run would export its FMUs.
    if !opts.in_process {
        crate::export::check_unit_libraries()?;
    }
    // The folder names its campaign (`hotbed campaign DIR --status`); the runs go on without.
    if let Err(e) = plan::write(runs, opts) {
        eprintln!("campaign: warning: the campaign's plan: {e}");
    }
    let mut states: Vec<RunState> = runs
        .iter()
        .map(|r| RunState {
            name: r.name.clone(),
            state: "pending".into(),
            macro_steps_done: 0,
            macro_steps_planned: 0,
            wall_seconds: 0.0,
            message: None,
        })
        .collect();
    let scenes: Vec<Scene> = runs.iter().map(|r| scene_of(r, opts)).collect();
    let total_work: f64 = scenes.iter().map(work).sum();
    let mut done_work = 0.0;
    // Work and wall time of the runs stepped in this invocation, for the ETA.
    let (mut rate_work, mut rate_wall) = (0.0, 0.0);
    let start = std::time::Instant::now();
    let mut stop = None;
    for (k, (r, scene)) in runs.iter().zip(&scenes).enumerate() {
        let dir = opts.out.join(&r.name);
        if let Some((done, planned, wall)) = finished(&dir) {
            states[k].state = "skipped (finished before)".into();
            states[k].macro_steps_done = done;
            states[k].macro_steps_planned = planned;
            states[k].wall_seconds = wall;
            done_work += work(scene);
            if !opts.quiet {
                println!(
                    "campaign: {}/{} {}: finished before, skipped",
                    k + 1,
                    runs.len(),
                    r.name
                );
            }
            continue;
        }
        let (ro, resume) = run_options(&dir, opts);
        if !opts.quiet {
            let eta = if rate_work > 0.0 {
                crate::units::hms((total_work - done_work) * rate_wall / rate_work)
            } else {
                "after the first run".into()
            };
            println!(
                "campaign: {}/{} {}: {} (elapsed {}, campaign ETA {eta})",
                k + 1,
                runs.len(),
                r.name,
                if resume { "resuming" } else { "starting" },
                crate::units::hms(start.elapsed().as_secs_f64()),
            );
        }
        let t0 = std::time::Instant::now();
        let result = crate::run::run_scene(scene, &ro);
        let wall = t0.elapsed().as_secs_f64();
        match result {
            Ok(rec) => {
                states[k].state = "finished".into();
                states[k].macro_steps_done = rec.steps as u64;
                states[k].wall_seconds = rec.wall_seconds;
                let w = work(scene);
                // The share of this run stepped now (a resumed run did part of it before).
                let share =
                    1.0 - rec.resumed_from_step.unwrap_or(0) as f64 / rec.steps.max(1) as f64;
                rate_work += w * share;
                rate_wall += wall;
                done_work += w;
            }
            // A signal while the bed was settled or fluidised stops the campaign as well (the
            // stage keeps its checkpoint).
            Err(e)
                if matches!(e, RunError::Interrupted { .. })
                    || crate::interrupt::requested().is_some() =>
            {
                states[k].state = "stopped".into();
                states[k].message = Some(e.to_string());
                stop = Some(e);
            }
            Err(e) => {
                states[k].state = "failed".into();
                states[k].message = Some(e.to_string());
                eprintln!("campaign: {}: failed: {e}", r.name);
            }
        }
        states[k].macro_steps_planned =
            crate::record::macro_steps(scene.time.t_end, scene.macro_step()) as u64;
        write_state(&opts.out, &states);
        if stop.is_some() {
            break;
        }
    }
    write_state(&opts.out, &states);
    if let Some(e) = stop {
        return Err(e);
    }
    let failed: Vec<&RunState> = states.iter().filter(|s| s.state == "failed").collect();
    if !failed.is_empty() {
        return Err(RunError::Io(format!(
            "campaign: {} of {} runs failed: {}",
            failed.len(),
            states.len(),
            failed
                .iter()
                .map(|s| format!("{}: {}", s.name, s.message.clone().unwrap_or_default()))
                .collect::<Vec<_>>()
                .join("; ")
        )));
    }
    Ok(states)
}

/// How a campaign runs the run in `dir`: resumed from its newest checkpoint if it has one
/// (then `true`), else fresh (a previous run's files there are moved aside, never overwritten).
fn run_options(dir: &Path, opts: &CampaignOptions) -> (RunOptions, bool) {
    let resume = !crate::checkpoint::list(&dir.join(crate::checkpoint::DIR)).is_empty();
    let ro = RunOptions {
        in_process: opts.in_process,
        quiet: opts.quiet,
        checkpoint_interval: opts.checkpoint_interval,
        out_dir: (!resume).then(|| dir.to_path_buf()),
        resume: resume.then(|| dir.to_path_buf()),
        refuse_overwrite: true,
        ..Default::default()
    };
    (ro, resume)
}

/// Run `k` (1-based) of the campaign alone, as its SLURM array task: skipped if finished,
/// resumed from its newest checkpoint if it has one, else started. The run's own folder is
/// locked (by the run), not the campaign's, so the tasks run side by side. With `bed_only`,
/// only the run's bed is made (settled, fluidised) into the bed cache.
pub fn run_task(
    runs: &[CampaignRun],
    opts: &CampaignOptions,
    k: usize,
) -> Result<RunState, RunError> {
    check_names(runs).map_err(RunError::Io)?;
    let n = runs.len();
    if k == 0 || k > n {
        return Err(RunError::Io(format!(
            "campaign --task {k}: the campaign has {n} run(s): give 1 to {n}"
        )));
    }
    let r = &runs[k - 1];
    let scene = scene_of(r, opts);
    let dir = opts.out.join(&r.name);
    let tag = format!("campaign: task {k}/{n} {}", r.name);
    let mut state = RunState {
        name: r.name.clone(),
        state: "pending".into(),
        macro_steps_done: 0,
        macro_steps_planned: crate::record::macro_steps(scene.time.t_end, scene.macro_step())
            as u64,
        wall_seconds: 0.0,
        message: None,
    };
    if opts.bed_only {
        // The bed's stages checkpoint at the run's interval, as in the run itself.
        let mut s = scene.clone();
        if let Some(c) = opts.checkpoint_interval {
            s.output.checkpoint_interval = c;
        }
        s.validate("(campaign --bed-only)")
            .map_err(|e| RunError::Io(e.to_string()))?;
        crate::export::dem_resources(&s)?;
        println!("{tag}: {}", crate::export::bed_status(&scene));
        state.state = "bed made".into();
        return Ok(state);
    }
    if let Some((done, planned, wall)) = finished(&dir) {
        if !opts.quiet {
            println!("{tag}: finished before, skipped");
        }
        state.state = "skipped (finished before)".into();
        state.macro_steps_done = done;
        state.macro_steps_planned = planned;
        state.wall_seconds = wall;
        return Ok(state);
    }
    std::fs::create_dir_all(&opts.out)
        .map_err(|e| RunError::Io(format!("{}: {e}", opts.out.display())))?;
    if !opts.in_process {
        crate::export::check_unit_libraries()?;
    }
    let (ro, resume) = run_options(&dir, opts);
    if !opts.quiet {
        println!("{tag}: {}", if resume { "resuming" } else { "starting" });
    }
    let rec = crate::run::run_scene(&scene, &ro)?;
    state.state = "finished".into();
    state.macro_steps_done = rec.steps as u64;
    state.wall_seconds = rec.wall_seconds;
    if !opts.quiet {
        println!(
            "{tag}: finished, {} macro steps in {}",
            rec.steps,
            crate::units::hms(rec.wall_seconds)
        );
    }
    Ok(state)
}

fn write_state(out: &Path, states: &[RunState]) {
    let f = out.join("campaign.json");
    let text = serde_json::to_string_pretty(states).unwrap_or_default();
    let tmp = out.join("campaign.json.tmp");
    if let Err(e) = std::fs::write(&tmp, text).and_then(|_| std::fs::rename(&tmp, &f)) {
        eprintln!("campaign: warning: {}: {e}", f.display());
    }
}
