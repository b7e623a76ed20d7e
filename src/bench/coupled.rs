//! `hotbed bench coupled SCENE`: a Scene B preset through the real coupled path, on its
//! prepared bed, side by side in one process: both FMUs and the master, the same units in
//! process, and the DEM alone on the same particles with the gas fields frozen (the peer: what
//! the particles cost without any coupling). Prints particle-steps/s of each and the share of
//! every stage per macro step (see [`crate::stages`]).

use crate::run::{run_scene, Record, RunOptions};
use crate::stages::{Stage, Times};

/// Options of `hotbed bench coupled`.
pub struct Options {
    pub scene: String,
    pub macro_steps: usize,
    pub threads: usize,
}

fn run(
    scene: &crate::scene::Scene,
    in_process: bool,
    t_end: f64,
    dir: &std::path::Path,
) -> Result<Record, String> {
    let o = RunOptions {
        out_dir: Some(dir.to_path_buf()),
        // One checkpoint at the start and one at the end, as every run writes them.
        checkpoint_interval: Some(1e9),
        ..super::opts("", in_process, t_end)
    };
    run_scene(scene, &o).map_err(|e| e.to_string())
}

/// The DEM state at the end of a run, from its final checkpoint (in-process units serialise
/// their state as plain bincode).
fn final_dem_state(dir: &std::path::Path) -> Result<crate::dem::unit::DemCore, String> {
    let root = dir.join(crate::checkpoint::DIR);
    let (_, ck) = crate::checkpoint::list(&root)
        .into_iter()
        .max()
        .ok_or_else(|| format!("{}: no checkpoint", root.display()))?;
    let f = ck.join("dem.state");
    let bytes = std::fs::read(&f).map_err(|e| format!("{}: {e}", f.display()))?;
    bincode::deserialize(&bytes).map_err(|e| format!("{}: {e}", f.display()))
}

pub fn bench(o: &Options) -> Result<(), String> {
    // Both the master and the FMUs' libraries size their thread pools from this.
    std::env::set_var("RAYON_NUM_THREADS", o.threads.to_string());
    let scene = crate::presets::load(&o.scene).map_err(|e| e.to_string())?;
    let h = scene.macro_step();
    let t_end = h * o.macro_steps as f64;
    let tmp = crate::interrupt::TempDir::new("hotbed-bench-coupled-")
        .map_err(|e| format!("cannot make a temporary folder: {e}"))?;
    // Prepares (or finds in the cache) the bed before anything is timed.
    eprintln!(
        "hotbed: bench coupled: preparing `{}` (cached after the first time)",
        scene.name
    );
    crate::export::dem_resources(&scene).map_err(|e| e.to_string())?;

    let inproc = run(&scene, true, t_end, &tmp.path().join("inprocess"))?;
    let st_in = inproc.stages.clone();
    let core = final_dem_state(&tmp.path().join("inprocess"))?;
    let n = core.solver.len();
    let sub = core.solver.substeps(h).map_err(|e| e.to_string())?;
    let per_run = (n * sub * o.macro_steps) as f64;

    // The DEM alone: the same particles and gas fields, no exchange.
    let mut solver = core.solver.clone();
    let gas = core.inputs.clone();
    let t1 = Times::now();
    let w = std::time::Instant::now();
    for _ in 0..o.macro_steps {
        solver.advance(h, Some(&gas)).map_err(|e| e.to_string())?;
    }
    let dem_alone = w.elapsed().as_secs_f64();
    let st_dem = Times::since(&t1);
    // `bench dem`'s measure: the same particles with no gas at all (no mapping to the grid;
    // over these few milliseconds the bed barely moves under gravity).
    let mut bare = core.solver.clone();
    let w = std::time::Instant::now();
    for _ in 0..o.macro_steps {
        bare.advance(h, None).map_err(|e| e.to_string())?;
    }
    let dem_bare = w.elapsed().as_secs_f64();

    let fmu = run(&scene, false, t_end, &tmp.path().join("fmu"))?;
    let st_fmu = fmu.stages.clone();

    println!(
        "coupled path on `{}`: {n} particles, {} macro steps of {h:e} s ({sub} DEM steps each), \
         scheme {}, RAYON_NUM_THREADS={}",
        scene.name, o.macro_steps, scene.coupling.scheme, o.threads
    );
    println!(
        "{:<36} {:>9} {:>18} {:>13} {:>13}",
        "path", "wall [s]", "particle-steps/s", "vs DEM alone", "vs bench dem"
    );
    let rate = |s: f64| per_run / s;
    for (label, s) in [
        ("DEM alone, no gas (bench dem)", dem_bare),
        ("DEM alone, gas fields frozen", dem_alone),
        ("in process (units called directly)", inproc.wall_seconds),
        ("FMUs + master", fmu.wall_seconds),
    ] {
        println!(
            "{label:<36} {s:>9.2} {:>18.3e} {:>12.1} % {:>12.1} %",
            rate(s),
            100.0 * dem_alone / s,
            100.0 * dem_bare / s
        );
    }
    let ck_in = st_in.get(Stage::Checkpoint).0;
    let ck_fmu = st_fmu.get(Stage::Checkpoint).0;
    println!(
        "without the start and end checkpoints ({ck_in:.2} s in process, {ck_fmu:.2} s through FMUs): \
         in process {:.1} % / {:.1} %, FMUs {:.1} % / {:.1} % of the DEM alone with gas / without",
        100.0 * dem_alone / (inproc.wall_seconds - ck_in),
        100.0 * dem_bare / (inproc.wall_seconds - ck_in),
        100.0 * dem_alone / (fmu.wall_seconds - ck_fmu),
        100.0 * dem_bare / (fmu.wall_seconds - ck_fmu)
    );
    println!();
    println!(
        "stage shares, in process (wall {:.2} s; stages inside a unit are part of its do_step):",
        inproc.wall_seconds
    );
    print_stages(
        &st_in,
        inproc.wall_seconds,
        o.macro_steps,
        Some(&st_dem),
        dem_alone,
    );
    println!();
    println!(
        "master view, through FMUs (wall {:.2} s; the units' own stages are timed inside their libraries):",
        fmu.wall_seconds
    );
    print_stages(&st_fmu, fmu.wall_seconds, o.macro_steps, None, 0.0);
    Ok(())
}

fn print_stages(st: &Times, wall: f64, steps: usize, dem: Option<&Times>, dem_wall: f64) {
    print!(
        "  {:<24} {:>9} {:>8} {:>9} {:>12}",
        "stage", "wall [s]", "share", "calls", "ms / macro"
    );
    if dem.is_some() {
        print!(" {:>16}", "DEM alone [s]");
    }
    println!();
    let mut in_units = 0.0;
    let mut master = 0.0;
    for s in Stage::ALL {
        let (sec, calls) = st.get(s);
        let alone = dem.map(|d| d.get(s).0).unwrap_or(0.0);
        if calls == 0 && alone == 0.0 {
            continue;
        }
        if s.in_unit() {
            in_units += sec;
        } else if !matches!(
            s,
            Stage::GasUnitStep | Stage::DemUnitStep | Stage::OtherUnitStep
        ) {
            master += sec;
        }
        print!(
            "  {:<24} {sec:>9.3} {:>7.1} % {calls:>9} {:>12.3}",
            s.name(),
            100.0 * sec / wall,
            1e3 * sec / steps as f64
        );
        if dem.is_some() {
            print!(" {alone:>16.3}");
        }
        println!();
    }
    let steps_s: f64 = [Stage::GasUnitStep, Stage::DemUnitStep, Stage::OtherUnitStep]
        .iter()
        .map(|s| st.get(*s).0)
        .sum();
    if in_units > 0.0 {
        println!(
            "  {:<24} {:>9.3} {:>7.1} %   (do_step time outside the timed unit stages: state checks, \
             input copies, unit bookkeeping)",
            "unit, untimed",
            steps_s - in_units,
            100.0 * (steps_s - in_units) / wall
        );
    }
    let other = wall - steps_s - master;
    println!(
        "  {:<24} {other:>9.3} {:>7.1} %   (scheme logic, link copies, extrapolation)",
        "master, untimed",
        100.0 * other / wall
    );
    if dem.is_some() {
        let timed: f64 = Stage::ALL
            .iter()
            .filter(|s| s.in_unit())
            .map(|s| dem.map(|d| d.get(*s).0).unwrap_or(0.0))
            .sum();
        println!("  DEM alone: {dem_wall:.3} s wall, of which {timed:.3} s in the stages above");
    }
}
