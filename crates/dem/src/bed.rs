//! Making beds: a jittered lattice settled under gravity (`Bed::Fill`), a fixed cubic array
//! (`Bed::CubicLattice`, scene A) or a file (`Bed::File`), and saving / loading settled beds.
//!
//! **Bed file** (text, version 1), particles in id order, full f64 precision (round-trips exactly):
//!
//! ```text
//! hotbed-bed 1
//! count <N>
//! # id x y z vx vy vz wx wy wz diameter density temperature fixed
//! 0 1.0e-3 ... 0
//! ```
//!
//! An exported DEM FMU carries its settled bed as `resources/bed.dat` ([`BED_RESOURCE`]); the unit
//! loads it at instantiation when present, else it builds the bed from the scene.

use super::coupling::Kernel;
use super::particles::Particles;
pub use super::size_draw::Rng;
use super::size_draw::{diameters, mean_volume};
use super::solver::{DemParams, DemSolver};
use super::DemError;
use hotbed_model::scene::{Bed, Packing, Scene};
use std::io::Write;
use std::path::Path;

/// A deposited bed's settling tests its kinetic energy from this time on \[s\]: it starts at
/// rest, so the test must wait for the contacts to load and the packing to compact under its
/// weight (3 mm preset: the kinetic energy peaks at ~0.04 s, under the threshold at ~0.13 s).
pub const DEPOSIT_TEST_FROM: f64 = 0.05;

/// File name of a settled bed in an FMU's resources folder.
pub const BED_RESOURCE: &str = "bed.dat";

pub use hotbed_model::scene::FILL_POROSITY;

/// A jittered simple-cubic lattice of `n` particles from the box bottom up, spacing 1.1 d_max,
/// jitter up to 0.025 d_max per coordinate (never overlapping).
pub fn jittered_lattice(scene: &Scene, n: usize, seed: u64) -> Result<Particles, DemError> {
    let d_max = scene.max_diameter();
    let s = 1.1 * d_max;
    let size = [scene.domain.lx, scene.domain.ly, scene.domain.lz];
    let nx = ((size[0] - d_max) / s).floor() as usize + 1;
    let ny = ((size[1] - d_max) / s).floor() as usize + 1;
    let layer = nx * ny;
    let layers = n.div_ceil(layer);
    let top = d_max + (layers - 1) as f64 * s;
    if top > size[2] {
        return Err(DemError::Setup(format!(
            "cannot place {n} particles of d = {d_max} m: the lattice needs a box {top:.4} m high, \
             the box is {} m",
            size[2]
        )));
    }
    let mut rng = Rng(seed ^ 0x5EED);
    let ds = diameters(scene, n, &mut rng);
    let sp = &scene.particles;
    let off = [
        0.5 * (size[0] - (nx - 1) as f64 * s),
        0.5 * (size[1] - (ny - 1) as f64 * s),
        0.5 * d_max,
    ];
    let mut p = Particles::default();
    for (k, d) in ds.iter().enumerate() {
        let (i, j, l) = (k % nx, (k / nx) % ny, k / layer);
        let mut jit = || (rng.uniform() - 0.5) * 0.05 * d_max;
        let x = [
            off[0] + i as f64 * s + jit(),
            off[1] + j as f64 * s + jit(),
            off[2] + l as f64 * s + jit().abs(),
        ];
        // Keep every sphere inside the box even with the jitter.
        let x: [f64; 3] = std::array::from_fn(|a| x[a].clamp(0.5 * d, size[a] - 0.5 * d));
        p.push(x, *d, sp.density, sp.temperature, false);
    }
    Ok(p)
}

/// Settle particles under gravity with no gas: the scene's contact law, a step of
/// min(t_c/10, max(dt_dem, ...)) and linear velocity damping `damping` \[1/s\], until the kinetic
/// energy per particle is below 1e-4 m g d (after a quarter of `settle_time`) or `settle_time`
/// elapses. Velocities and spins are zeroed at the end.
pub fn settle(
    scene: &Scene,
    particles: Particles,
    settle_time: f64,
    damping: f64,
) -> Result<Particles, DemError> {
    settle_with(scene, particles, settle_time, damping, 10.0)
}

/// [`settle`] with a step of t_c / `steps_per_contact` (>= 5, the solver's limit).
pub fn settle_with(
    scene: &Scene,
    particles: Particles,
    settle_time: f64,
    damping: f64,
    steps_per_contact: f64,
) -> Result<Particles, DemError> {
    settle_resumable(
        scene,
        particles,
        settle_time,
        damping,
        steps_per_contact,
        None,
        &|_| {},
    )
}

/// Checkpoints of a long bed-preparation stage (settling here, fluidising in
/// the application's bed preparation): written every `interval` s of wall time and when a signal stops the
/// stage, so the same command goes on where it stopped, bit for bit. Removed when the stage
/// finishes.
#[derive(Clone, Debug)]
pub struct StageCheckpoints {
    /// The checkpoint: a file for settling, a folder for fluidising.
    pub path: std::path::PathBuf,
    /// Wall seconds between checkpoints.
    pub interval: f64,
    /// Stop, with a checkpoint, after this many steps in this call, as a signal would (for the
    /// tests, and to slice a long stage).
    pub stop_after: Option<u64>,
    /// The name of a signal that asks the stage to stop (polled every step; the application
    /// passes its signal watcher, a library user [`no_signal`] or their own).
    pub signal: fn() -> Option<&'static str>,
}

/// A [`StageCheckpoints::signal`] that never asks to stop.
pub fn no_signal() -> Option<&'static str> {
    None
}

/// Where a long stage says how far it is (the application: stderr; the DEM unit: the FMI
/// logger).
pub type Progress<'a> = &'a dyn Fn(&str);

impl StageCheckpoints {
    /// After `done` steps in this call, the last checkpoint written at `last`: whether to write
    /// one now, and why to stop after it (a signal's name, or "request" for `stop_after`).
    pub fn poll(&self, done: u64, last: std::time::Instant) -> (bool, Option<&'static str>) {
        let stop = match (self.signal)() {
            Some(sig) => Some(sig),
            None => self.stop_after.filter(|&n| done >= n).map(|_| "request"),
        };
        (
            stop.is_some() || last.elapsed().as_secs_f64() >= self.interval,
            stop,
        )
    }
}

/// A settling checkpoint: the solver after `step` steps of the settling whose `key` it holds.
#[derive(serde::Deserialize)]
struct SettleCheckpoint {
    format: u32,
    key: String,
    step: u64,
    solver: DemSolver,
}

/// [`SettleCheckpoint`] borrowed, for writing (the same bytes).
#[derive(serde::Serialize)]
struct SettleCheckpointRef<'a> {
    format: u32,
    key: &'a str,
    step: u64,
    solver: &'a DemSolver,
}

/// What a settling checkpoint must agree with, beyond the bed key in its file name.
fn settle_key(
    p: &Particles,
    test_from: Option<f64>,
    settle_time: f64,
    damping: f64,
    steps_per_contact: f64,
) -> String {
    // A settling tested from a quarter of its time on keeps its old key.
    let from = test_from.map_or(String::new(), |t| format!("|from {t:e}"));
    format!(
        "settle 1|{}|{settle_time:e}|{damping:e}|{steps_per_contact:e}{from}|{:016x}",
        p.len(),
        fmi2_shell::hash::fnv1a64(&bincode::serialize(&p.x).unwrap_or_default())
    )
}

/// The step that the settling checkpoint at `path` holds, read from its head (not the whole
/// state, which is hundreds of MB for the 1 mm bed); None if there is none.
pub fn settling_step(path: &Path) -> Option<u64> {
    /// The leading fields of [`SettleCheckpoint`] (bincode writes fields in order).
    #[derive(serde::Deserialize)]
    struct Head {
        format: u32,
        _key: String,
        step: u64,
    }
    let f = std::fs::File::open(path).ok()?;
    let h: Head = bincode::deserialize_from(std::io::BufReader::new(f)).ok()?;
    (h.format == 1).then_some(h.step)
}

fn load_settle(path: &Path, key: &str, progress: Progress) -> Option<SettleCheckpoint> {
    let sum = path.with_extension("settling.fnv64");
    if !sum.exists() {
        return None;
    }
    let bytes = match hotbed_model::hashed::read(path, &sum) {
        Ok(b) => b,
        Err(e) => {
            progress(&format!("{e}: settling from the start"));
            return None;
        }
    };
    let c: SettleCheckpoint = bincode::deserialize(&bytes).ok()?;
    if c.format != 1 || c.key != key {
        progress(&format!(
            "{}: written for another settling: settling from the start",
            path.display()
        ));
        return None;
    }
    Some(c)
}

fn save_settle(path: &Path, c: &SettleCheckpointRef) -> Result<(), DemError> {
    let err = |f: &Path, e: std::io::Error| DemError::File {
        file: f.display().to_string(),
        why: e.to_string(),
    };
    let bytes = bincode::serialize(c).map_err(|e| DemError::File {
        file: path.display().to_string(),
        why: e.to_string(),
    })?;
    if let Some(d) = path.parent() {
        std::fs::create_dir_all(d).map_err(|e| err(d, e))?;
    }
    // A kill at any point keeps the last checkpoint whole (see hotbed_model::hashed).
    hotbed_model::hashed::write(path, &path.with_extension("settling.fnv64"), &bytes).map_err(
        |why| DemError::File {
            file: path.display().to_string(),
            why,
        },
    )
}

/// [`settle_with`], checkpointed to `ck` (see [`StageCheckpoints`]): a checkpoint there that
/// matches this settling is resumed. A signal (or `stop_after`) stops it with a
/// [`DemError::Stopped`] after writing the checkpoint.
pub fn settle_resumable(
    scene: &Scene,
    particles: Particles,
    settle_time: f64,
    damping: f64,
    steps_per_contact: f64,
    ck: Option<&StageCheckpoints>,
    progress: Progress,
) -> Result<Particles, DemError> {
    settle_from(
        scene,
        particles,
        None,
        settle_time,
        damping,
        steps_per_contact,
        ck,
        progress,
    )
}

/// [`settle_resumable`] with the kinetic-energy test from `test_from` s on (None: from a
/// quarter of the settling on) and at most `settle_time` s of settling.
#[allow(clippy::too_many_arguments)]
pub fn settle_from(
    scene: &Scene,
    particles: Particles,
    test_from: Option<f64>,
    settle_time: f64,
    damping: f64,
    steps_per_contact: f64,
    ck: Option<&StageCheckpoints>,
    progress: Progress,
) -> Result<Particles, DemError> {
    let key = settle_key(
        &particles,
        test_from,
        settle_time,
        damping,
        steps_per_contact,
    );
    let resumed = ck.and_then(|c| load_settle(&c.path, &key, progress));
    let (mut s, k0) = match resumed {
        Some(c) => {
            if let Some(ck) = ck {
                progress(&format!(
                    "settling resumed from {} (step {})",
                    ck.path.display(),
                    c.step
                ));
            }
            (c.solver, c.step as usize)
        }
        None => {
            let mut params = DemParams::from_scene(scene);
            params.damping = damping;
            let kernel = Kernel::new(
                scene.domain.grid(),
                scene.particles.kernel_width.clamp(0.5, 3.5),
            )
            .map_err(DemError::Setup)?;
            let mut s = DemSolver::with_params(params.clone(), particles, kernel.clone())?;
            // The fastest step the criterion allows.
            params.dt = s.contact_time() / steps_per_contact.max(5.0);
            let particles = std::mem::take(&mut s.particles);
            (DemSolver::with_params(params, particles, kernel)?, 0)
        }
    };
    let n = s.len().max(1) as f64;
    let m = s.particles.mass.iter().sum::<f64>() / n;
    let d = s.particles.diameter.iter().sum::<f64>() / n;
    let g = scene.gas.gravity.iter().map(|x| x * x).sum::<f64>().sqrt();
    let ke_small = 1e-4 * m * g * d * n;
    let steps = (settle_time / s.params.dt).ceil() as usize;
    let mut last_ck = std::time::Instant::now();
    let (started, mut last_print) = (std::time::Instant::now(), std::time::Instant::now());
    for k in k0..steps {
        s.step()?;
        let tested = || match test_from {
            Some(t) => (k + 1) as f64 * s.params.dt >= t,
            None => (k as f64) > 0.25 * steps as f64,
        };
        if k % 200 == 199 && tested() && s.kinetic_energy() < ke_small {
            break;
        }
        // A long settling (the 1 mm bed: tens of minutes) says where it is.
        if k % 200 == 199 && last_print.elapsed().as_secs_f64() >= 30.0 {
            last_print = std::time::Instant::now();
            let rate = (k + 1 - k0) as f64 / started.elapsed().as_secs_f64();
            progress(&format!(
                "settling {} particles: step {} of at most {steps} (t = {:.4} s), kinetic energy {:.2e} of the threshold, ETA at most {}",
                s.len(),
                k + 1,
                s.time,
                s.kinetic_energy() / ke_small,
                hotbed_model::units::hms((steps - k - 1) as f64 / rate)
            ));
        }
        let Some(c) = ck else { continue };
        let (write, stop) = c.poll((k + 1 - k0) as u64, last_ck);
        if write {
            let state = SettleCheckpointRef {
                format: 1,
                key: &key,
                step: (k + 1) as u64,
                solver: &s,
            };
            save_settle(&c.path, &state)?;
            last_ck = std::time::Instant::now();
        }
        if let Some(by) = stop {
            return Err(DemError::Stopped(format!(
                "settling stopped by {by} at step {} of {steps} (t = {:.4} s): its checkpoint is {}; the same command goes on from there",
                k + 1,
                s.time,
                c.path.display()
            )));
        }
    }
    if let Some(c) = ck {
        let _ = std::fs::remove_file(&c.path);
        let _ = std::fs::remove_file(c.path.with_extension("settling.fnv64"));
    }
    let mut p = s.particles;
    for i in 0..p.len() {
        p.v[i] = [0.0; 3];
        p.w[i] = [0.0; 3];
        p.force[i] = [0.0; 3];
        p.torque[i] = [0.0; 3];
    }
    Ok(in_id_order(p))
}

/// The particles reordered by id.
pub fn in_id_order(mut p: Particles) -> Particles {
    let mut perm: Vec<u32> = (0..p.len() as u32).collect();
    perm.sort_by_key(|&k| p.id[k as usize]);
    p.permute(&perm);
    p
}

/// Whether the scene's bed is a deposited `fill` that the preparation fluidises next: it then
/// settles there, in the gas that carries it (the application's preparation), and is not settled without gas
/// first only to be lifted again (the bed cache key says so too).
pub fn settled_in_gas(scene: &Scene) -> bool {
    matches!(
        scene.particles.bed,
        Bed::Fill {
            packing: Packing::Deposition,
            ..
        }
    ) && scene.preparation.as_ref().is_some_and(|p| p.fluidize)
}

/// Build the scene's bed. `scene_dir` resolves a relative `Bed::File` path.
pub fn build_bed(scene: &Scene, scene_dir: Option<&Path>) -> Result<Particles, DemError> {
    build_bed_resumable(scene, scene_dir, None, &|_| {})
}

/// [`build_bed`] with a `Fill` bed's settling checkpointed to `ck` (see [`settle_resumable`]).
pub fn build_bed_resumable(
    scene: &Scene,
    scene_dir: Option<&Path>,
    ck: Option<&StageCheckpoints>,
    progress: Progress,
) -> Result<Particles, DemError> {
    let sp = &scene.particles;
    let mut p = match &sp.bed {
        Bed::Fill {
            height,
            seed,
            settle_time,
            packing,
        } => {
            let area = scene.domain.lx * scene.domain.ly;
            let n = ((1.0 - FILL_POROSITY) * area * height / mean_volume(scene)).round() as usize;
            match packing {
                Packing::Lattice => {
                    let lattice = jittered_lattice(scene, n.max(1), *seed)?;
                    settle_resumable(scene, lattice, *settle_time, 10.0, 10.0, ck, progress)?
                }
                Packing::Deposition => {
                    let bed = super::deposit::deposit(scene, n.max(1), *seed)?;
                    if settled_in_gas(scene) {
                        bed
                    } else {
                        let from = Some(DEPOSIT_TEST_FROM);
                        settle_from(scene, bed, from, *settle_time, 10.0, 10.0, ck, progress)?
                    }
                }
            }
        }
        Bed::CubicLattice {
            count,
            spacing,
            origin,
        } => {
            let mut p = Particles::default();
            for k in 0..count[2] {
                for j in 0..count[1] {
                    for i in 0..count[0] {
                        let x = [
                            origin[0] + (i as f64 + 0.5) * spacing,
                            origin[1] + (j as f64 + 0.5) * spacing,
                            origin[2] + (k as f64 + 0.5) * spacing,
                        ];
                        p.push(x, sp.diameter, sp.density, sp.temperature, sp.fixed);
                    }
                }
            }
            p
        }
        Bed::File { path } => {
            let full = match scene_dir {
                Some(d) => d.join(path),
                None => Path::new(path).to_path_buf(),
            };
            load_bed(&full)?
        }
    };
    if sp.fixed {
        for f in p.fixed.iter_mut() {
            *f = true;
        }
        p.refresh_all();
    }
    Ok(p)
}

/// Write a bed file (see module doc).
pub fn save_bed(path: &Path, p: &Particles) -> Result<(), DemError> {
    let err = |e: std::io::Error| DemError::File {
        file: path.display().to_string(),
        why: e.to_string(),
    };
    let f = std::fs::File::create(path).map_err(err)?;
    let mut w = std::io::BufWriter::new(f);
    write_bed(&mut w, p).map_err(err)?;
    w.flush().map_err(err)
}

/// The bytes of the bed file of `p` ([`save_bed`]'s).
pub fn bed_bytes(p: &Particles) -> Vec<u8> {
    let mut out = Vec::new();
    write_bed(&mut out, p).expect("writing into memory cannot fail");
    out
}

fn write_bed(w: &mut impl Write, p: &Particles) -> std::io::Result<()> {
    let p = in_id_order(p.clone());
    writeln!(w, "hotbed-bed 1")?;
    writeln!(w, "count {}", p.len())?;
    writeln!(
        w,
        "# id x y z vx vy vz wx wy wz diameter density temperature fixed"
    )?;
    for i in 0..p.len() {
        let (x, v, o) = (p.x[i], p.v[i], p.w[i]);
        writeln!(
            w,
            "{} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e} {}",
            p.id[i],
            x[0],
            x[1],
            x[2],
            v[0],
            v[1],
            v[2],
            o[0],
            o[1],
            o[2],
            p.diameter[i],
            p.density[i],
            p.temperature[i],
            p.fixed[i] as u8
        )?;
    }
    Ok(())
}

/// Read a bed file written by [`save_bed`].
pub fn load_bed(path: &Path) -> Result<Particles, DemError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| DemError::File {
        file: file.clone(),
        why: e.to_string(),
    })?;
    parse_bed(&bytes, &file)
}

/// Read a bed file's bytes; `file` names it in errors.
pub fn parse_bed(bytes: &[u8], file: &str) -> Result<Particles, DemError> {
    let file = file.to_string();
    let bad = |line: usize, why: String| DemError::File {
        file: file.clone(),
        why: format!("line {line}: {why}"),
    };
    let text = std::str::from_utf8(bytes).map_err(|e| DemError::File {
        file: file.clone(),
        why: format!("not UTF-8 text: {e}"),
    })?;
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, "hotbed-bed 1")) => {}
        Some((_, l)) => {
            return Err(bad(
                1,
                format!(
                    "header `{}` is not `hotbed-bed 1` (not a bed file, or another version)",
                    hotbed_model::units::quote(l)
                ),
            ))
        }
        None => return Err(bad(1, "empty file".into())),
    }
    let count: usize = match lines.next() {
        Some((_, l)) if l.starts_with("count ") => l[6..]
            .trim()
            .parse()
            .map_err(|_| bad(2, format!("bad count `{}`", hotbed_model::units::quote(l))))?,
        _ => return Err(bad(2, "missing `count N`".into())),
    };
    let mut p = Particles::default();
    for (ln, l) in lines {
        let l = l.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let f: Vec<&str> = l.split_whitespace().collect();
        if f.len() != 14 {
            return Err(bad(ln + 1, format!("{} columns, expected 14", f.len())));
        }
        let num = |k: usize| -> Result<f64, DemError> {
            f[k].parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    bad(
                        ln + 1,
                        format!(
                            "column {} = `{}` is not a number",
                            k + 1,
                            hotbed_model::units::quote(f[k])
                        ),
                    )
                })
        };
        let id: u32 = f[0].parse().map_err(|_| {
            bad(
                ln + 1,
                format!("bad id `{}`", hotbed_model::units::quote(f[0])),
            )
        })?;
        if id as usize != p.len() {
            return Err(bad(
                ln + 1,
                format!("id {id}: ids must run 0, 1, 2, ... (expected {})", p.len()),
            ));
        }
        let d = num(10)?;
        let rho = num(11)?;
        let t = num(12)?;
        if !(d > 0.0 && rho > 0.0 && t > 0.0) {
            return Err(bad(
                ln + 1,
                "diameter, density and temperature must be positive".into(),
            ));
        }
        p.push([num(1)?, num(2)?, num(3)?], d, rho, t, f[13] == "1");
        let i = p.len() - 1;
        p.v[i] = [num(4)?, num(5)?, num(6)?];
        p.w[i] = [num(7)?, num(8)?, num(9)?];
    }
    if p.len() != count {
        return Err(bad(
            2,
            format!("count says {count} particles, the file holds {}", p.len()),
        ));
    }
    Ok(p)
}
