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
    /// Rounds of all four paths, one after the other (figures are medians over them).
    pub repeat: usize,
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

/// Median of a few numbers.
fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    if v.len() % 2 == 1 {
        v[m]
    } else {
        0.5 * (v[m - 1] + v[m])
    }
}

pub fn bench(o: &Options) -> Result<(), String> {
    // Both the master and the FMUs' libraries size their thread pools from this.
    std::env::set_var("RAYON_NUM_THREADS", o.threads.to_string());
    let scene = crate::presets::load(&o.scene).map_err(|e| e.to_string())?;
    let h = scene.macro_step();
    let t_end = h * o.macro_steps as f64;
    let rounds = o.repeat.max(1);
    let tmp = crate::interrupt::TempDir::new("hotbed-bench-coupled-")
        .map_err(|e| format!("cannot make a temporary folder: {e}"))?;
    // Prepares (or finds in the cache) the bed before anything is timed.
    eprintln!(
        "hotbed: bench coupled: preparing `{}` (cached after the first time)",
        scene.name
    );
    crate::export::dem_resources(&scene).map_err(|e| e.to_string())?;

    // Rounds of the four paths one after the other: on a shared machine the speed drifts by
    // 10 % and more between minutes, so each path's figure is its median over the rounds, and
    // each ratio the median of the rounds' ratios (paths of one round ran side by side).
    let mut walls: Vec<[f64; 4]> = Vec::new();
    let mut ck: Vec<[f64; 2]> = Vec::new();
    let (mut st_in, mut st_dem, mut st_fmu) =
        (Times::default(), Times::default(), Times::default());
    let mut start: Option<crate::dem::unit::DemCore> = None;
    let (mut n, mut sub) = (0, 0);
    for r in 0..rounds {
        let dir = tmp.path().join(format!("round{r}"));
        let inproc = run(&scene, true, t_end, &dir.join("inprocess"))?;
        // The DEM alone starts every round from the first round's end state: the same work.
        if start.is_none() {
            let core = final_dem_state(&dir.join("inprocess"))?;
            n = core.solver.len();
            sub = core.solver.substeps(h).map_err(|e| e.to_string())?;
            start = Some(core);
        }
        let core = start.as_ref().expect("set above");
        // The DEM alone: the same particles and gas fields, no exchange.
        let mut solver = core.solver.clone();
        let gas = core.inputs.clone();
        let t1 = Times::now();
        let w = std::time::Instant::now();
        for _ in 0..o.macro_steps {
            solver.advance(h, Some(&gas)).map_err(|e| e.to_string())?;
        }
        let dem_alone = w.elapsed().as_secs_f64();
        let dem_stages = Times::since(&t1);
        // `bench dem`'s measure: the same particles with no gas at all (no mapping to the
        // grid; over these few milliseconds the bed barely moves under gravity).
        let mut bare = core.solver.clone();
        let w = std::time::Instant::now();
        for _ in 0..o.macro_steps {
            bare.advance(h, None).map_err(|e| e.to_string())?;
        }
        let dem_bare = w.elapsed().as_secs_f64();
        let fmu = run(&scene, false, t_end, &dir.join("fmu"))?;
        walls.push([dem_bare, dem_alone, inproc.wall_seconds, fmu.wall_seconds]);
        ck.push([
            inproc.stages.get(Stage::Checkpoint).0,
            fmu.stages.get(Stage::Checkpoint).0,
        ]);
        eprintln!(
            "hotbed: bench coupled: round {}/{rounds}: bench dem {dem_bare:.2} s, gas frozen \
             {dem_alone:.2} s, in process {:.2} s, FMUs {:.2} s",
            r + 1,
            inproc.wall_seconds,
            fmu.wall_seconds
        );
        (st_in, st_dem, st_fmu) = (inproc.stages, dem_stages, fmu.stages);
    }
    let per_run = (n * sub * o.macro_steps) as f64;
    let col = |k: usize| walls.iter().map(|w| w[k]).collect::<Vec<f64>>();
    let ratio = |num: usize, den: usize| {
        median(&walls.iter().map(|w| w[num] / w[den]).collect::<Vec<f64>>())
    };

    println!(
        "coupled path on `{}`: {n} particles, {} macro steps of {h:e} s ({sub} DEM steps each), \
         scheme {}, RAYON_NUM_THREADS={}, {rounds} round(s) (median, min-max)",
        scene.name, o.macro_steps, scene.coupling.scheme, o.threads
    );
    println!(
        "{:<36} {:>9} {:>15} {:>18} {:>13} {:>13}",
        "path", "wall [s]", "min-max [s]", "particle-steps/s", "vs DEM alone", "vs bench dem"
    );
    for (k, label) in [
        "DEM alone, no gas (bench dem)",
        "DEM alone, gas fields frozen",
        "in process (units called directly)",
        "FMUs + master",
    ]
    .iter()
    .enumerate()
    {
        let c = col(k);
        let (lo, hi) = (
            c.iter().copied().fold(f64::INFINITY, f64::min),
            c.iter().copied().fold(0.0, f64::max),
        );
        println!(
            "{label:<36} {:>9.2} {:>15} {:>18.3e} {:>12.1} % {:>12.1} %",
            median(&c),
            format!("{lo:.2}-{hi:.2}"),
            per_run / median(&c),
            100.0 * ratio(1, k),
            100.0 * ratio(0, k)
        );
    }
    let without = |k: usize, c: usize, den: usize| {
        median(
            &walls
                .iter()
                .zip(&ck)
                .map(|(w, ck)| w[den] / (w[k] - ck[c]))
                .collect::<Vec<f64>>(),
        )
    };
    println!(
        "without the start and end checkpoints (median {:.2} s in process, {:.2} s through FMUs; a \
         run writes one every output.checkpoint_interval): in process {:.1} % / {:.1} %, FMUs \
         {:.1} % / {:.1} % of the DEM alone with gas / without",
        median(&ck.iter().map(|c| c[0]).collect::<Vec<f64>>()),
        median(&ck.iter().map(|c| c[1]).collect::<Vec<f64>>()),
        100.0 * without(2, 0, 1),
        100.0 * without(2, 0, 0),
        100.0 * without(3, 1, 1),
        100.0 * without(3, 1, 0)
    );
    let last = walls.last().expect("at least one round");
    println!();
    println!(
        "stage shares, in process, last round (wall {:.2} s; stages inside a unit are part of its do_step):",
        last[2]
    );
    print_stages(&st_in, last[2], o.macro_steps, Some(&st_dem), last[1]);
    println!();
    println!(
        "master view, through FMUs, last round (wall {:.2} s; the units' own stages are timed inside their libraries):",
        last[3]
    );
    print_stages(&st_fmu, last[3], o.macro_steps, None, 0.0);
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
