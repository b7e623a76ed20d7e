//! DEM throughput bench on a dense settled bed of 2 mm glass in the seed's 0.21 m x 0.015 m box
//! (Table 2: k_n 1e4 N/m, k_t 3212.7 N/m, e_n 0.97, beta_0 0.33, friction 0.1, dt 2.5e-6 s,
//! skin 0.15 d, gravity, no gas), and a LIGGGHTS data-file export of the same bed.

use crate::dem::batch::ContactPath;
use crate::dem::bed::{jittered_lattice, load_bed, save_bed, settle_with};
use crate::dem::isa::ForceIsa;
use crate::dem::neighbour::WALL_KEY0;
use crate::dem::particles::Particles;
use crate::dem::solver::DemSolver;
use crate::dem::vec3::{norm2, sub};
use crate::dem::DemError;
use crate::scene::{Integrator, Scene, Tangential};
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
    /// Mean coordination number at the end: 2 x overlapping particle pairs / N.
    pub coordination: f64,
    /// Wall contacts per particle at the end.
    pub wall_contacts_per_particle: f64,
    /// Bed porosity in the slab 0.2 h .. 0.8 h (h: bed height) at the end.
    pub porosity: f64,
    /// FNV-1a hash of the final positions and velocities in id order (equal hashes: identical runs).
    pub state_hash: u64,
    /// Bytes a DEM step must move per particle at the least (see [`streamed_bytes`]).
    pub streamed_bytes_per_particle_step: f64,
    /// Memory copy bandwidth on the same pool \[bytes/s\] (see [`copy_bandwidth`]).
    pub copy_bandwidth: f64,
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
pub fn bench_height(n: usize) -> f64 {
    let layer = 95.0 * 6.0; // lattice particles per layer at spacing 1.1 d
    ((n as f64 / layer).ceil() * 0.0022 + 0.01).max(0.05)
}

/// Settling time limit of the bench bed \[s\] (step t_c/5): the top of the 1.1 d lattice falls
/// about 40 % of its height (0.13 s free fall for 50k particles), then the damped bed comes to
/// rest.
pub const SETTLE_TIME: f64 = 0.6;
/// Beds larger than this are copies of the settled bed of this size stacked on each other
/// (pouring 130k particles from a lattice would take ~1e10 particle-steps).
pub const STACK_BASE: usize = 50_000;
/// Settling time limit of the seams between stacked copies \[s\] (they close by < 1 d).
pub const SEAM_SETTLE_TIME: f64 = 0.1;
/// Velocity damping while settling \[1/s\].
pub const SETTLE_DAMPING: f64 = 20.0;

/// The settled bench bed of about `n_target` particles, cached under the system temp folder
/// (`hotbed_dem_bench_v2_<n>.dat`): a jittered lattice settled with damping until the kinetic
/// energy is below 1e-4 m g d per particle (at most [`SETTLE_TIME`]).
pub fn bench_bed(n_target: usize) -> Result<(Scene, Particles), DemError> {
    let scene = bench_scene(bench_height(n_target));
    let file: PathBuf = std::env::temp_dir().join(format!("hotbed_dem_bench_v2_{n_target}.dat"));
    if file.exists() {
        if let Ok(p) = load_bed(&file) {
            return Ok((scene, p));
        }
    }
    let p = if n_target <= STACK_BASE {
        let lattice = jittered_lattice(&scene, n_target, 7)?;
        settle_with(&scene, lattice, SETTLE_TIME, SETTLE_DAMPING, 5.0)?
    } else {
        // Stack copies of the settled base bed, keep the lowest n_target, let the seams settle.
        let (_, base) = bench_bed(STACK_BASE)?;
        let top = (0..base.len())
            .map(|i| base.x[i][2] + 0.5 * base.diameter[i])
            .fold(0.0, f64::max);
        let shift = top + 0.05 * scene.particles.diameter;
        let mut all: Vec<(f64, usize, usize)> = Vec::new();
        for k in 0..n_target.div_ceil(base.len()) {
            for i in 0..base.len() {
                all.push((base.x[i][2] + k as f64 * shift, k, i));
            }
        }
        all.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut p = Particles::default();
        for &(z, _, i) in &all[..n_target] {
            let x = [base.x[i][0], base.x[i][1], z];
            p.push(
                x,
                base.diameter[i],
                base.density[i],
                base.temperature[i],
                false,
            );
        }
        settle_with(&scene, p, SEAM_SETTLE_TIME, SETTLE_DAMPING, 5.0)?
    };
    save_bed(&file, &p)?;
    Ok((scene, p))
}

/// Time `steps` DEM steps (rounded up to whole communication steps) of the settled bed on a
/// pool of `threads` threads, the contact law by `path` ([`DemSolver::set_contact_path`]), the
/// force pass's compiled copy `isa` ([`DemSolver::set_force_isa`]) and the tangential model
/// `tangential`.
pub fn bench(
    n_particles_target: usize,
    threads: usize,
    steps: usize,
    integrator: Integrator,
    config: (ContactPath, ForceIsa, Tangential),
) -> Result<BenchResult, DemError> {
    bench_synced(n_particles_target, threads, steps, integrator, config, None)
}

/// What `t` threads could reach at most on this host: `t` independent 1-thread solvers of the
/// same bed at once (each its own pool and copy of the particles, their timed steps started
/// together); their particle-steps/s summed is the ceiling. Nothing is shared between them, so
/// what the sum misses of `t` times one solver alone is the host's (shared cores, caches,
/// memory, a hypervisor), and what a `t`-thread run misses of the sum is the solver's own.
pub fn independent_ceiling(
    n_particles_target: usize,
    t: usize,
    steps: usize,
    integrator: Integrator,
    config: (ContactPath, ForceIsa, Tangential),
) -> Result<Vec<BenchResult>, DemError> {
    let start = std::sync::Barrier::new(t);
    let runs: Vec<Result<BenchResult, DemError>> = std::thread::scope(|sc| {
        let hs: Vec<_> = (0..t)
            .map(|_| {
                let start = &start;
                sc.spawn(move || {
                    bench_synced(
                        n_particles_target,
                        1,
                        steps,
                        integrator,
                        config,
                        Some(start),
                    )
                })
            })
            .collect();
        hs.into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(DemError::Setup("a bench thread panicked".into())))
            })
            .collect()
    });
    runs.into_iter().collect()
}

/// [`bench`], the timed steps started once every thread waiting on `start` is ready.
fn bench_synced(
    n_particles_target: usize,
    threads: usize,
    steps: usize,
    integrator: Integrator,
    (path, isa, tangential): (ContactPath, ForceIsa, Tangential),
    start: Option<&std::sync::Barrier>,
) -> Result<BenchResult, DemError> {
    // Waits once, at the latest when dropped: a thread that fails before its timed steps
    // still releases the others.
    struct WaitOnce<'a>(Option<&'a std::sync::Barrier>);
    impl WaitOnce<'_> {
        fn wait(&mut self) {
            if let Some(b) = self.0.take() {
                b.wait();
            }
        }
    }
    impl Drop for WaitOnce<'_> {
        fn drop(&mut self) {
            self.wait();
        }
    }
    let mut start = WaitOnce(start);
    let (mut scene, p) = bench_bed(n_particles_target)?;
    scene.particles.integrator = integrator;
    scene.particles.tangential = tangential;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| DemError::Setup(e.to_string()))?;
    pool.install(|| {
        let mut s = DemSolver::new(&scene, p)?;
        s.set_contact_path(path);
        s.set_force_isa(isa);
        // Whole communication steps of dt_fluid (10 DEM steps), as the FMU takes them.
        let h = scene.time.dt_fluid;
        let sub = s.substeps(h)?;
        // Warm-up: first forces, caches.
        for _ in 0..2 {
            s.advance(h, None)?;
        }
        let b0 = s.list.builds;
        let macro_steps = steps.div_ceil(sub);
        let steps = macro_steps * sub;
        start.wait();
        let t0 = std::time::Instant::now();
        for _ in 0..macro_steps {
            s.advance(h, None)?;
        }
        let seconds = t0.elapsed().as_secs_f64();
        let (coordination, walls) = contacts(&s);
        let streamed = streamed_bytes(&s);
        let bandwidth = copy_bandwidth();
        Ok(BenchResult {
            n_particles: s.len(),
            threads,
            steps,
            seconds,
            particle_steps_per_second: (s.len() * steps) as f64 / seconds,
            bytes_per_particle: s.bytes_per_particle(),
            coordination,
            wall_contacts_per_particle: walls,
            porosity: porosity(&s.particles, &scene),
            state_hash: state_hash(&s.particles),
            rebuilds: s.list.builds - b0,
            streamed_bytes_per_particle_step: streamed,
            copy_bandwidth: bandwidth,
        })
    })
}

/// The fewest bytes one DEM step moves per particle, if every array it touches streamed through
/// memory once (no cache reuse, nothing read twice): positions, velocities and spins read and
/// written (Euler drifts in the force pass), force and torque read and written, diameter, mass,
/// inverse mass and inertia and the list's reference positions read; per neighbour-list entry the
/// partner and key read (4 + 4) and the tangential history and touch flag read and written
/// (2 x 24 + 2), and the list's start index.
pub fn streamed_bytes(s: &DemSolver) -> f64 {
    let n = s.len().max(1) as f64;
    let per_particle = 3.0 * 2.0 * 24.0 + 2.0 * 2.0 * 24.0 + 4.0 * 8.0 + 24.0 + 4.0;
    let entries = s.list.j.len() as f64 / n;
    per_particle + entries * (4.0 + 4.0 + 2.0 * 24.0 + 2.0)
}

/// Memory copy bandwidth of the current rayon pool \[bytes/s\]: best of 3 parallel copies of
/// 64 MiB (far beyond the caches), counting the bytes read and written.
pub fn copy_bandwidth() -> f64 {
    use rayon::prelude::*;
    let n = 8 << 20;
    let a = vec![1.0f64; n];
    let mut b = vec![0.0f64; n];
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let t0 = std::time::Instant::now();
        b.par_chunks_mut(1 << 16)
            .zip(a.par_chunks(1 << 16))
            .for_each(|(d, s)| d.copy_from_slice(s));
        best = best.min(t0.elapsed().as_secs_f64());
    }
    std::hint::black_box(&b);
    2.0 * 8.0 * n as f64 / best
}

/// Mean coordination number (2 x overlapping pairs / N) and wall contacts per particle.
pub fn contacts(s: &DemSolver) -> (f64, f64) {
    let p = &s.particles;
    let size = s.params.size;
    let (mut pairs, mut walls) = (0usize, 0usize);
    for i in 0..p.len() {
        let ri = 0.5 * p.diameter[i];
        for &jj in &s.list.j[s.list.start[i] as usize..s.list.start[i + 1] as usize] {
            if jj < WALL_KEY0 {
                let j = jj as usize;
                let rs = ri + 0.5 * p.diameter[j];
                if norm2(sub(p.x[j], p.x[i])) < rs * rs {
                    pairs += 1;
                }
            } else {
                let w = (jj - WALL_KEY0) as usize;
                let a = w / 2;
                let gap = if w.is_multiple_of(2) {
                    p.x[i][a]
                } else {
                    size[a] - p.x[i][a]
                };
                if gap < ri {
                    walls += 1;
                }
            }
        }
    }
    let n = p.len().max(1) as f64;
    (2.0 * pairs as f64 / n, walls as f64 / n)
}

/// Volume of a sphere of radius r centred at height zc inside the slab z0 < z < z1 \[m3\].
fn sphere_in_slab(zc: f64, r: f64, z0: f64, z1: f64) -> f64 {
    // Volume of the sphere below height z: pi (r h^2 - h^3/3) with h = z - (zc - r) clamped.
    let below = |z: f64| {
        let h = (z - (zc - r)).clamp(0.0, 2.0 * r);
        std::f64::consts::PI * (r * h * h - h * h * h / 3.0)
    };
    below(z1) - below(z0)
}

/// Porosity of the bed in the slab 0.2 h < z < 0.8 h, h = the bed height (mean top of the
/// highest 1 % of the particles), exact sphere-slab volumes.
pub fn porosity(p: &Particles, scene: &Scene) -> f64 {
    if p.is_empty() {
        return 1.0;
    }
    let mut tops: Vec<f64> = (0..p.len())
        .map(|i| p.x[i][2] + 0.5 * p.diameter[i])
        .collect();
    tops.sort_by(|a, b| b.total_cmp(a));
    let k = (p.len() / 100).max(1);
    let h = tops[..k].iter().sum::<f64>() / k as f64;
    let (z0, z1) = (0.2 * h, 0.8 * h);
    let solid: f64 = (0..p.len())
        .map(|i| sphere_in_slab(p.x[i][2], 0.5 * p.diameter[i], z0, z1))
        .sum();
    1.0 - solid / (scene.domain.lx * scene.domain.ly * (z1 - z0))
}

/// FNV-1a over the bits of positions and velocities in id order.
pub fn state_hash(p: &Particles) -> u64 {
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by_key(|&i| p.id[i]);
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for i in order {
        for v in p.x[i].iter().chain(p.v[i].iter()) {
            for b in v.to_bits().to_le_bytes() {
                h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    h
}

/// Run the bench for the given sizes, thread counts, contact paths, compiled copies and
/// tangential models (every combination, see [`bench`]) and print a table; the last column is
/// the speed-up of a thread count's first row over the size's first row (threads), and of its
/// other rows over its first (path, copy or model).
pub fn print_bench(
    sizes: &[usize],
    threads: &[usize],
    steps: usize,
    integrator: Integrator,
    (paths, isas, tangentials): (&[ContactPath], &[ForceIsa], &[Tangential]),
    ceiling: bool,
) -> Result<(), DemError> {
    println!("DEM bench: 2 mm glass, settled bed, dt 2.5e-6 s, {steps} steps, {integrator:?}");
    println!(
        "contacts: the contact law one contact at a time (scalar) or 8 lanes at once (lanes, \
         AVX-512; this CPU: {}); all give the same bits (state hash)",
        if crate::dem::batch::has_lanes() {
            "has it"
        } else {
            "has it not, so auto runs scalar and lanes-base is the lanes' loop unvectorised"
        }
    );
    println!(
        "isa: the force pass compiled for the baseline x86-64 (base) or for x86-64-v3 (v3, AVX2 \
         and FMA enabled, no multiply-add fused; auto takes it where the CPU has it; this CPU: \
         {}); the same bits",
        if crate::dem::isa::has_v3() {
            "has it"
        } else {
            "has it not"
        }
    );
    println!(
        "tangential: the spring rotated keeping its length, Coulomb on the whole force (rescaled, \
         the seed's and the default) or LIGGGHTS's tangential history (liggghts: projected, \
         Coulomb on the spring force; the model bench/liggghts/run.sh times LIGGGHTS with)"
    );
    println!(
        "Z: mean coordination number (contacts per particle, each pair counted for both); walls: \
         wall contacts per particle; porosity in the slab 0.2-0.8 of the bed height"
    );
    println!(
        "B/p-step: the fewest bytes a step moves per particle (every touched array streamed once); \
         of copy bw: that traffic at the measured speed over the memory copy bandwidth of the same \
         threads (1 = memory-bound)"
    );
    if ceiling && threads.iter().any(|&t| t > 1) {
        println!(
            "ceiling: below each thread count above 1, that many independent 1-thread solvers of \
             the bed at once (nothing shared): what this host gives that many threads at most"
        );
    }
    println!(
        "{:>9} {:>7} {:>9} {:>11} {:>10} {:>6} {:>6} {:>9} {:>8} {:>9} {:>11} {:>16} {:>8} {:>4} {:>10}",
        "particles",
        "threads",
        "time [s]",
        "p-steps/s",
        "B/particle",
        "Z",
        "walls",
        "porosity",
        "rebuilds",
        "B/p-step",
        "of copy bw",
        "state hash",
        "contacts",
        "isa",
        "tangential"
    );
    for &n in sizes {
        let mut base = None;
        for &t in threads {
            let mut first_rate = None;
            let mut first = None;
            let configs = paths.iter().flat_map(|&p| {
                isas.iter()
                    .flat_map(move |&i| tangentials.iter().map(move |&g| (p, i, g)))
            });
            for (path, isa, tangential) in configs {
                let r = bench(n, t, steps, integrator, (path, isa, tangential))?;
                let speedup = first_rate
                    .or(base)
                    .map(|b: f64| r.particle_steps_per_second / b);
                base.get_or_insert(r.particle_steps_per_second);
                first_rate.get_or_insert(r.particle_steps_per_second);
                first.get_or_insert((r.particle_steps_per_second, (path, isa, tangential)));
                println!(
                "{:>9} {:>7} {:>9.3} {:>11.4e} {:>10.0} {:>6.2} {:>6.3} {:>9.4} {:>8} {:>9.0} {:>10.1}% {:016x} {:>8} {:>4} {:>10} {}",
                r.n_particles,
                r.threads,
                r.seconds,
                r.particle_steps_per_second,
                r.bytes_per_particle,
                r.coordination,
                r.wall_contacts_per_particle,
                r.porosity,
                r.rebuilds,
                r.streamed_bytes_per_particle_step,
                100.0 * r.streamed_bytes_per_particle_step * r.particle_steps_per_second
                    / r.copy_bandwidth,
                r.state_hash,
                path.label(),
                isa.label(),
                match tangential {
                    Tangential::Rescaled => "rescaled",
                    Tangential::LiggghtsHistory => "liggghts",
                },
                speedup.map(|s| format!("x{s:.2}")).unwrap_or_default()
            );
            }
            // The distance to this host's limit for t threads, as a printed number.
            if let (true, Some((rate, config))) = (ceiling && t > 1, first) {
                let ceiling: f64 = independent_ceiling(n, t, steps, integrator, config)?
                    .iter()
                    .map(|r| r.particle_steps_per_second)
                    .sum();
                println!(
                    "{:>9} {t:>7} independent 1-thread solvers at once (the host's ceiling for \
                     {t}-way work): {ceiling:.4e} p-steps/s together{}; {t} threads reach {:.1} % \
                     of it",
                    "",
                    base.filter(|_| threads.first() == Some(&1))
                        .map(|b| format!(", x{:.2} of 1 thread alone", ceiling / b))
                        .unwrap_or_default(),
                    100.0 * rate / ceiling
                );
            }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The ceiling's solvers do the bench's own work: each of the independent 1-thread runs
    /// ends in the state of a 2-thread run of the same bed (same hash, bit for bit), so their
    /// summed speed is a like-for-like ceiling for it.
    #[test]
    fn independent_solvers_do_the_benchs_work() {
        let config = (ContactPath::Auto, ForceIsa::Auto, Tangential::Rescaled);
        let (n, steps) = (600, 40);
        let one = bench(n, 2, steps, Integrator::VelocityVerlet, config).expect("bench");
        let runs =
            independent_ceiling(n, 2, steps, Integrator::VelocityVerlet, config).expect("ceiling");
        assert_eq!(runs.len(), 2);
        for r in &runs {
            assert_eq!(
                (r.n_particles, r.steps, r.threads),
                (one.n_particles, one.steps, 1)
            );
            assert_eq!(r.state_hash, one.state_hash);
            assert!(r.particle_steps_per_second > 0.0);
        }
    }
}
