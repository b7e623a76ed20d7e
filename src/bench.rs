//! `hotbed bench ...`: benchmarks that print figures (nothing here is asserted).

pub mod coupled;
pub mod dem;
pub mod gas;
pub mod precision;
pub mod ranks;
pub mod skips;
pub mod stability;

use crate::run::{run_scene, Frame, RunOptions};

/// `hotbed bench gas`: time per fluid step and ICCG iterations per solve.
pub fn gas() -> Result<(), String> {
    crate::bench::gas::bench(200, true);
    Ok(())
}

/// The named choices of `hotbed bench dem` (each as its flag's value).
pub struct DemChoices<'a> {
    pub integrator: &'a str,
    pub contacts: &'a str,
    pub isa: &'a str,
    pub tangential: &'a str,
    /// Print the host's ceiling for each thread count above 1 (see
    /// [`crate::bench::dem::independent_ceiling`]).
    pub ceiling: bool,
}

/// `hotbed bench dem`: particle-steps per second on dense settled beds.
pub fn dem(
    particles: &[usize],
    threads: &[usize],
    steps: usize,
    liggghts_data: Option<&std::path::Path>,
    c: DemChoices,
) -> Result<(), String> {
    let DemChoices {
        integrator,
        contacts,
        isa,
        tangential,
        ceiling,
    } = c;
    use crate::dem::batch::ContactPath;
    use crate::dem::isa::ForceIsa;
    use crate::scene::{Integrator, Tangential};
    let isas = choice::<&[ForceIsa]>(
        "--isa",
        isa,
        &[
            ("auto", &[ForceIsa::Auto]),
            ("baseline", &[ForceIsa::Baseline]),
            ("both", &[ForceIsa::Baseline, ForceIsa::Auto]),
        ],
    )?;
    let paths = choice::<&[ContactPath]>(
        "--contacts",
        contacts,
        &[
            ("auto", &[ContactPath::Auto]),
            ("scalar", &[ContactPath::Scalar]),
            ("lanes", &[ContactPath::Lanes]),
            ("both", &[ContactPath::Scalar, ContactPath::Lanes]),
        ],
    )?;
    let tangentials = choice::<&[Tangential]>(
        "--tangential",
        tangential,
        &[
            ("rescaled", &[Tangential::Rescaled]),
            ("liggghts_history", &[Tangential::LiggghtsHistory]),
            ("both", &[Tangential::Rescaled, Tangential::LiggghtsHistory]),
        ],
    )?;
    let integrator = choice(
        "--integrator",
        integrator,
        &[
            ("euler", Integrator::Euler),
            ("velocity_verlet", Integrator::VelocityVerlet),
        ],
    )?;
    if let Some(dir) = liggghts_data {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        for &n in particles {
            let (scene, bed) = crate::bench::dem::bench_bed(n).map_err(|e| e.to_string())?;
            let f = dir.join(format!("bed_{n}.data"));
            let size = [scene.domain.lx, scene.domain.ly, scene.domain.lz];
            crate::bench::dem::write_liggghts_data(&f, &bed, size).map_err(|e| e.to_string())?;
            println!("wrote {} ({} particles)", f.display(), bed.len());
        }
    }
    crate::bench::dem::print_bench(
        particles,
        threads,
        steps,
        integrator,
        (paths, isas, tangentials),
        ceiling,
    )
    .map_err(|e| e.to_string())
}

/// The value of option `flag` named `value` among `choices`, or an error that names the flag, the
/// value and the choices.
fn choice<T: Copy>(flag: &str, value: &str, choices: &[(&str, T)]) -> Result<T, String> {
    match choices.iter().find(|(name, _)| *name == value) {
        Some(&(_, v)) => Ok(v),
        None => {
            let names: Vec<&str> = choices.iter().map(|(name, _)| *name).collect();
            Err(format!(
                "{flag}: unknown value '{value}' (expected one of: {})",
                names.join(", ")
            ))
        }
    }
}

fn opts(out: &str, in_process: bool, t_end: f64) -> RunOptions {
    RunOptions {
        out_dir: Some(std::env::temp_dir().join(out)),
        in_process,
        quiet: true,
        no_output: true,
        t_end: Some(t_end),
        ..Default::default()
    }
}

/// `hotbed bench overhead`: the same scene coupled through the FMUs and in process.
///
/// Both paths run single-threaded (RAYON_NUM_THREADS=1 unless set) and alternate, best of 3, so
/// the CPU time compares the same work; wall time is printed beside it. The master's resume
/// checkpoints are off (through the FMU they cost a state copy and a checksum more).
pub fn overhead(scene: &str, t_end: f64) -> Result<(), String> {
    if std::env::var("RAYON_NUM_THREADS").is_err() {
        std::env::set_var("RAYON_NUM_THREADS", "1");
    }
    let s = crate::presets::load(scene).map_err(|e| e.to_string())?;
    println!(
        "FMI boundary cost on scene `{}`, {t_end} s simulated, scheme {}, RAYON_NUM_THREADS={}",
        s.name,
        s.coupling.scheme,
        std::env::var("RAYON_NUM_THREADS").unwrap_or_default()
    );
    let mut best = [[f64::INFINITY; 2]; 2];
    let mut last: [Option<Frame>; 2] = [None, None];
    for rep in 0..3 {
        for (k, inproc) in [false, true].into_iter().enumerate() {
            let mut o = opts(&format!("hotbed-overhead-{k}"), inproc, t_end);
            o.no_checkpoints = true;
            let r = run_scene(&s, &o).map_err(|e| e.to_string())?;
            let cpu = r.cpu_seconds;
            best[k][0] = best[k][0].min(r.wall_seconds);
            best[k][1] = best[k][1].min(cpu);
            last[k] = r.last;
            println!(
                "  rep {rep}: {:<10} wall {:.3} s, cpu {:.2} s ({} macro steps)",
                if inproc { "in-process" } else { "FMU" },
                r.wall_seconds,
                cpu,
                r.steps
            );
        }
    }
    println!(
        "best of 3: FMU wall {:.3} s / cpu {:.2} s; in-process wall {:.3} s / cpu {:.2} s",
        best[0][0], best[0][1], best[1][0], best[1][1]
    );
    println!(
        "FMI boundary overhead: {:+.2} % (cpu), {:+.2} % (wall)",
        100.0 * (best[0][1] / best[1][1] - 1.0),
        100.0 * (best[0][0] / best[1][0] - 1.0)
    );
    if let (Some(a), Some(b)) = (&last[0], &last[1]) {
        println!(
            "max |T_gas difference| between the paths: {:e} K",
            max_diff(&a.t_gas, &b.t_gas)
        );
    }
    Ok(())
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// `hotbed bench coupling`: each scheme at several macro steps against a tight reference, as a
/// table: the Scene B sweep of [`precision`] (without its diagrams).
pub fn coupling_study(scene: &str, t_end: f64) -> Result<(), String> {
    let s = crate::presets::load(scene).map_err(|e| e.to_string())?;
    let sweep = precision::scene_b_sweep(&s, t_end, &[], &precision::B_MACRO_STEPS, true)?;
    let keys: Vec<&str> = sweep.metrics.iter().map(|m| m.key).collect();
    println!("columns: wall time, then {}", keys.join(", "));
    Ok(())
}

/// `hotbed bench iterations`: coupling iterations per macro step of the iterative scheme with
/// each interface update (constant, Aitken, IQN-ILS without and with reuse of past steps) on
/// the same scene, run in process, side by side.
pub fn iterations(scene: &str, t_end: f64, tolerance: f64) -> Result<(), String> {
    let base = crate::presets::load(scene).map_err(|e| e.to_string())?;
    println!(
        "iterative coupling on `{}` to t = {t_end} s, h = {} s, tolerance {tolerance:e} (scaled rms residual), at most 50 iterations",
        base.name,
        base.macro_step()
    );
    println!(
        "{:<28} {:>10} {:>6} {:>10} {:>9}",
        "interface update", "mean iters", "max", "unit steps", "time [s]"
    );
    for (label, relax, omega, reuse) in [
        ("constant 0.5", "constant", 0.5, 0),
        ("aitken (start 0.5)", "aitken", 0.5, 0),
        ("iqn_ils, no reuse", "iqn_ils", 0.5, 0),
        ("iqn_ils, reuse 8 steps", "iqn_ils", 0.5, 8),
    ] {
        let mut s = base.clone();
        s.coupling.relaxation = relax.into();
        s.coupling.omega = omega;
        s.coupling.reuse = reuse;
        s.coupling.tolerance = tolerance;
        s.coupling.max_iterations = 50;
        let mut o = opts("hotbed-bench-iterations", true, t_end);
        o.scheme = Some("iterative".into());
        match run_scene(&s, &o) {
            Ok(run) => {
                let it = &run.coupling_iterations;
                let mean = it.iter().sum::<usize>() as f64 / it.len().max(1) as f64;
                println!(
                    "{:<28} {:>10.2} {:>6} {:>10} {:>9.2}",
                    label,
                    mean,
                    it.iter().max().unwrap_or(&0),
                    it.iter().sum::<usize>() * 2,
                    run.wall_seconds
                );
            }
            Err(e) => println!("{label:<28} failed: {e}"),
        }
    }
    Ok(())
}
