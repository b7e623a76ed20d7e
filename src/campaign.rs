//! `hotbed campaign`: many runs, one after another, that survive being stopped. Each run has
//! its own folder under the campaign folder; a finished run (its summary says every planned
//! macro step ran) is skipped, a stopped or killed one resumes from its newest checkpoint, and a
//! new one starts. The same command started again continues where the campaign stopped, in this
//! session or a later one. `campaign.json` in the campaign folder lists every run's state.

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

/// Where each run of the campaign stands, one line each, without running anything: finished,
/// in progress (its newest checkpoint), or pending with its bed's stage in the bed cache.
pub fn status(runs: &[CampaignRun], opts: &CampaignOptions) -> Vec<String> {
    if let Err(e) = check_names(runs) {
        return vec![format!("campaign: {e}")];
    }
    runs.iter()
        .enumerate()
        .map(|(k, r)| {
            let scene = scene_of(r, opts);
            let dir = opts.out.join(&r.name);
            let planned = crate::record::macro_steps(scene.time.t_end, scene.macro_step());
            let what = if let Some((done, _, wall)) = finished(&dir) {
                format!(
                    "finished, {done} macro steps in {}",
                    crate::units::hms(wall)
                )
            } else if let Some((step, at)) =
                crate::checkpoint::list(&dir.join(crate::checkpoint::DIR))
                    .into_iter()
                    .max()
            {
                format!(
                    "in progress, checkpoint at macro step {step} of {planned} (t = {:.4} s of \
                     {} s, written {} ago)",
                    step as f64 * scene.macro_step(),
                    scene.time.t_end,
                    crate::outdir::age(&at)
                )
            } else {
                format!("pending; {}", crate::export::bed_status(&scene))
            };
            format!("campaign: {}/{} {}: {what}", k + 1, runs.len(), r.name)
        })
        .collect()
}

/// Names a run may not have: the campaign's own files in its folder.
const RESERVED: [&str; 3] = [
    "campaign.json",
    "campaign.json.tmp",
    crate::outdir::LOCK_FILE,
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
    std::fs::create_dir_all(&opts.out)
        .map_err(|e| RunError::Io(format!("{}: {e}", opts.out.display())))?;
    crate::interrupt::sweep_dead_temp();
    let _lock = crate::outdir::lock_out(&opts.out).map_err(RunError::Io)?;
    // Every run needs both unit libraries: look before the first bed is prepared (minutes),
    // not when each run would export its FMUs.
    if !opts.in_process {
        crate::export::check_unit_libraries()?;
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
        let resume = !crate::checkpoint::list(&dir.join(crate::checkpoint::DIR)).is_empty();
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
        let ro = RunOptions {
            in_process: opts.in_process,
            quiet: opts.quiet,
            checkpoint_interval: opts.checkpoint_interval,
            out_dir: (!resume).then(|| dir.clone()),
            resume: resume.then(|| dir.clone()),
            refuse_overwrite: true,
            ..Default::default()
        };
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

fn write_state(out: &Path, states: &[RunState]) {
    let f = out.join("campaign.json");
    let text = serde_json::to_string_pretty(states).unwrap_or_default();
    let tmp = out.join("campaign.json.tmp");
    if let Err(e) = std::fs::write(&tmp, text).and_then(|_| std::fs::rename(&tmp, &f)) {
        eprintln!("campaign: warning: {}: {e}", f.display());
    }
}
