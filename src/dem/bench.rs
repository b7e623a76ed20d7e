//! DEM throughput bench on a dense settled bed of 2 mm glass in the seed's 0.21 m x 0.015 m box
//! (Table 2: k_n 1e4 N/m, k_t 3212.7 N/m, e_n 0.97, beta_0 0.33, friction 0.1, dt 2.5e-6 s,
//! skin 0.15 d, gravity, no gas), and a LIGGGHTS data-file export of the same bed.

use super::bed::{jittered_lattice, load_bed, save_bed, settle};
use super::particles::Particles;
use super::solver::DemSolver;
use super::DemError;
use crate::scene::Scene;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Bench figures.
#[derive(Clone, Debug)]
pub struct BenchResult {
    pub n_particles: usize,
    pub threads: usize,
    pub steps: usize,
    /// Wall time of the timed steps \[s\].
    pub seconds: f64,
    pub particle_steps_per_second: f64,
    /// Bytes per particle: all array capacities incl. list and history, / N.
    pub bytes_per_particle: f64,
    /// Contacts (overlapping pairs and walls) per particle at the end.
    pub contacts_per_particle: f64,
    /// Neighbour-list builds during the timed steps.
    pub rebuilds: u64,
}

/// The bench scene: box 0.21 x 0.015 x `height` m, 2 mm glass.
pub fn bench_scene(height: f64) -> Scene {
    let text = format!(
        r#"
name = "bench_dem"
[time]
t_end = 1.0
dt_fluid = 2.5e-5
dem_substeps = 10
[domain]
lx = 0.21
ly = 0.015
lz = {height}
cells = [30, 2, {nz}]
[gas]
model = "ideal_gas"
viscosity = 1.8e-5
conductivity = 0.026
cp = 1010
temperature = 300
[gas.boundaries]
x_min = {{ kind = "no_slip" }}
x_max = {{ kind = "no_slip" }}
y_min = {{ kind = "no_slip" }}
y_max = {{ kind = "no_slip" }}
z_min = {{ kind = "no_slip" }}
z_max = {{ kind = "no_slip" }}
[particles]
diameter = 0.002
density = 2526
cp = 840
temperature = 300
e_n = 0.97
beta_0 = 0.33
friction = 0.1
k_n = 10000
k_t = 3212.7
skin = 0.15
[particles.bed]
kind = "cubic_lattice"
count = [1, 1, 1]
spacing = 0.002
origin = [0.0, 0.0, 0.0]
"#,
        nz = ((height / 0.0075).round() as usize).max(1)
    );
    Scene::from_toml(&text, "bench_dem").expect("the bench scene is valid")
}

/// Box height that holds `n` particles as a settled bed with head room \[m\].
fn bench_height(n: usize) -> f64 {
    let layer = 95.0 * 6.0; // lattice particles per layer at spacing 1.1 d
    ((n as f64 / layer).ceil() * 0.0022 + 0.01).max(0.05)
}

/// The settled bench bed of about `n_target` particles, cached under the system temp folder
/// (`hotbed_dem_bench_<n>.dat`): a jittered lattice settled for 0.1 s with damping.
pub fn bench_bed(n_target: usize) -> Result<(Scene, Particles), DemError> {
    let scene = bench_scene(bench_height(n_target));
    let file: PathBuf = std::env::temp_dir().join(format!("hotbed_dem_bench_{n_target}.dat"));
    if file.exists() {
        if let Ok(p) = load_bed(&file) {
            return Ok((scene, p));
        }
    }
    let lattice = jittered_lattice(&scene, n_target, 7)?;
    let p = settle(&scene, lattice, 0.1, 20.0)?;
    save_bed(&file, &p)?;
    Ok((scene, p))
}

/// Time `steps` DEM steps of the settled bed on a pool of `threads` threads.
pub fn bench(
    n_particles_target: usize,
    threads: usize,
    steps: usize,
) -> Result<BenchResult, DemError> {
    let (scene, p) = bench_bed(n_particles_target)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| DemError::Setup(e.to_string()))?;
    pool.install(|| {
        let mut s = DemSolver::new(&scene, p)?;
        // Warm-up: first forces, caches.
        for _ in 0..20 {
            s.step()?;
        }
        let b0 = s.list.builds;
        let t0 = std::time::Instant::now();
        for _ in 0..steps {
            s.step()?;
        }
        let seconds = t0.elapsed().as_secs_f64();
        let contacts = s.list.entries.iter().filter(|e| e.f != [0.0; 3]).count();
        Ok(BenchResult {
            n_particles: s.len(),
            threads,
            steps,
            seconds,
            particle_steps_per_second: (s.len() * steps) as f64 / seconds,
            bytes_per_particle: s.bytes_per_particle(),
            contacts_per_particle: contacts as f64 / s.len() as f64,
            rebuilds: s.list.builds - b0,
        })
    })
}

/// Run the bench for the given sizes and thread counts and print a table.
pub fn print_bench(sizes: &[usize], threads: &[usize], steps: usize) -> Result<(), DemError> {
    println!("DEM bench: 2 mm glass, settled bed, dt 2.5e-6 s, {steps} steps");
    println!(
        "{:>9} {:>7} {:>10} {:>14} {:>10} {:>9} {:>8}",
        "particles", "threads", "time [s]", "p-steps/s", "B/particle", "contacts", "rebuilds"
    );
    for &n in sizes {
        let mut base = None;
        for &t in threads {
            let r = bench(n, t, steps)?;
            let speedup = base.map(|b: f64| r.particle_steps_per_second / b);
            base.get_or_insert(r.particle_steps_per_second);
            println!(
                "{:>9} {:>7} {:>10.3} {:>14.4e} {:>10.0} {:>9.2} {:>8} {}",
                r.n_particles,
                r.threads,
                r.seconds,
                r.particle_steps_per_second,
                r.bytes_per_particle,
                r.contacts_per_particle,
                r.rebuilds,
                speedup.map(|s| format!("x{s:.2}")).unwrap_or_default()
            );
        }
    }
    Ok(())
}

/// Write particles as a LIGGGHTS data file (atom_style granular: id type diameter density x y z),
/// box [0, size], ids from 1.
pub fn write_liggghts_data(path: &Path, p: &Particles, size: [f64; 3]) -> Result<(), DemError> {
    let err = |e: std::io::Error| DemError::File {
        file: path.display().to_string(),
        why: e.to_string(),
    };
    let f = std::fs::File::create(path).map_err(err)?;
    let mut w = std::io::BufWriter::new(f);
    writeln!(
        w,
        "LIGGGHTS data file written by hotbed (settled DEM bench bed)\n"
    )
    .map_err(err)?;
    writeln!(w, "{} atoms\n1 atom types\n", p.len()).map_err(err)?;
    writeln!(w, "0 {:e} xlo xhi", size[0]).map_err(err)?;
    writeln!(w, "0 {:e} ylo yhi", size[1]).map_err(err)?;
    writeln!(w, "0 {:e} zlo zhi\n", size[2]).map_err(err)?;
    writeln!(w, "Atoms\n").map_err(err)?;
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by_key(|&i| p.id[i]);
    for i in order {
        let x = p.x[i];
        writeln!(
            w,
            "{} 1 {:e} {:e} {:e} {:e} {:e}",
            p.id[i] + 1,
            p.diameter[i],
            p.density[i],
            x[0],
            x[1],
            x[2]
        )
        .map_err(err)?;
    }
    w.flush().map_err(err)
}
