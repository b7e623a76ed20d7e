//! `hotbed bench skips [SCENE]`: what each skip of work a scene does not need saves, measured
//! against the full model on the same scene, side by side in one run, with the difference in
//! the results it causes.
//!
//! | skip | full model | skip |
//! |---|---|---|
//! | fixed particles | a reduced Scene A whose fixed particles take the full DEM path (neighbour list, contacts, integrator at t_c/10, stencils every step; `particles.skips.fixed_particles = false`) | the same scene as it runs: no contacts, no motion, stencils once |
//! | energy off | SCENE made isothermal, `gas.energy = true` | `gas.energy = false` |
//! | constant density | SCENE isothermal, energy off, ideal gas | `constant_density` at the initial density (no equation of state) |
//! | DEM alone | SCENE coupled | the DEM unit alone, the gas fields held at the gas's initial ones |
//! | gas alone | SCENE coupled | the gas unit alone, porosity, drag and heat fields held at the DEM's initial ones |
//! | neighbour rebuilds | SCENE coupled, the list rebuilt every DEM step (`particles.skips.half_skin_rebuild = false`) | rebuilt only once a particle moved half the skin |
//!
//! Each pair runs in process, alternating, best wall time of `reps` (the stepping loop only),
//! single-threaded unless RAYON_NUM_THREADS is set. The difference is the relative L2 (and
//! the largest absolute difference) over cells of the fields the skip could change, at the end.

use crate::master::coupling::Connections;
use crate::master::unit::real_blocks;
use crate::run::{macro_steps, make_units, run_scene, Frame, RunOptions};
use crate::scene::{Bed, Boundary, FluidModel, Scene};
use std::fmt::Write as _;
use std::path::Path;

/// One measured skip.
#[derive(Clone, Debug)]
pub struct SkipRow {
    pub skip: &'static str,
    pub scene: String,
    /// Best wall time of the full model and of the skip \[s\].
    pub full_s: f64,
    pub skip_s: f64,
    /// Fields compared, with their relative L2 and largest absolute difference.
    pub fields: Vec<(String, f64, f64)>,
    /// Whether the skip is exact (its result should equal the full model's to round-off).
    pub exact: bool,
    pub note: &'static str,
}

impl SkipRow {
    pub fn saved_percent(&self) -> f64 {
        100.0 * (1.0 - self.skip_s / self.full_s)
    }
    /// The largest relative L2 difference over the compared fields.
    pub fn difference(&self) -> f64 {
        self.fields.iter().map(|f| f.1).fold(0.0, f64::max)
    }
}

/// The fields at the end of a run, by name (`porosity`, `T_gas`, `T_solid`, `u_x`, `u_z`).
type Fields = Vec<(String, Vec<f64>)>;
/// A run's wall time \[s\] and its fields at the end.
type Timed = (f64, Fields);

fn from_frame(f: &Frame) -> Fields {
    vec![
        ("porosity".into(), f.porosity.clone()),
        ("T_gas".into(), f.t_gas.clone()),
        ("T_solid".into(), f.t_solid.clone()),
        ("u_x".into(), f.u_x.clone()),
        ("u_z".into(), f.u_z.clone()),
    ]
}

fn field<'a>(f: &'a Fields, name: &str) -> Option<&'a [f64]> {
    f.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_slice())
}

/// Relative L2 and largest absolute difference of `a` against `b` over the finite cells of
/// both; temperatures are compared as rises above `t_ref`.
fn compare(a: &Fields, b: &Fields, names: &[&str], t_ref: f64) -> Vec<(String, f64, f64)> {
    names
        .iter()
        .filter_map(|&n| {
            let (x, y) = (field(a, n)?, field(b, n)?);
            let off = if n.starts_with("T_") { t_ref } else { 0.0 };
            let (mut num, mut den, mut max) = (0.0, 0.0, 0.0f64);
            for (p, q) in x.iter().zip(y) {
                if p.is_finite() && q.is_finite() {
                    num += (p - q) * (p - q);
                    den += (q - off) * (q - off);
                    max = max.max((p - q).abs());
                }
            }
            let rel = if num == 0.0 {
                0.0
            } else {
                (num / den.max(1e-300)).sqrt()
            };
            Some((n.to_string(), rel, max))
        })
        .collect()
}

fn opts(tag: &str) -> RunOptions {
    RunOptions {
        in_process: true,
        quiet: true,
        no_output: true,
        no_checkpoints: true,
        out_dir: Some(
            std::env::temp_dir().join(format!("hotbed-skips-{tag}-{}", std::process::id())),
        ),
        ..Default::default()
    }
}

/// A coupled run: (wall time of the stepping loop, fields at the end).
pub fn coupled(scene: &Scene, tag: &str) -> Result<(f64, Fields), String> {
    let r = run_scene(scene, &opts(tag)).map_err(|e| format!("{}: {e}", scene.name))?;
    let last = r.last.ok_or("the run recorded nothing")?;
    Ok((r.wall_seconds, from_frame(&last)))
}

/// One unit alone (`"gas"` or `"dem"`), its inputs held at the other unit's initial outputs:
/// (wall time of the stepping loop, its output fields at the end).
pub fn standalone(scene: &Scene, unit: &str, tag: &str) -> Result<(f64, Fields), String> {
    let e = |e: &dyn std::fmt::Display| format!("{unit} alone on {}: {e}", scene.name);
    let out = opts(tag).out_dir.unwrap_or_default();
    std::fs::create_dir_all(&out).map_err(|x| e(&x))?;
    let mut units = make_units(scene, &out, true).map_err(|x| e(&x))?;
    let t_end = scene.time.t_end;
    for u in units.iter_mut() {
        u.setup(0.0, Some(t_end)).map_err(|x| e(&x))?;
        u.enter_init().map_err(|x| e(&x))?;
        u.exit_init().map_err(|x| e(&x))?;
    }
    let mut links = Connections::by_name(&units).map_err(|x| e(&x))?;
    links.transfer(&mut units, None).map_err(|x| e(&x))?;
    let k = units
        .iter()
        .position(|u| u.name() == unit)
        .ok_or_else(|| e(&"no such unit"))?;
    let h = scene.macro_step();
    let n = macro_steps(t_end, h);
    let start = std::time::Instant::now();
    for i in 0..n {
        let t = i as f64 * h;
        let step = if i + 1 == n { t_end - t } else { h };
        units[k].do_step(t, step).map_err(|x| e(&x))?;
    }
    let wall = start.elapsed().as_secs_f64();
    let u = &mut units[k];
    let blocks = real_blocks(u.description());
    let mut f = Fields::new();
    use crate::interface::{DemToGas, GasToDem};
    for (name, key) in [
        ("porosity", DemToGas::Porosity.name()),
        ("T_gas", GasToDem::TGas.name()),
        ("u_x", GasToDem::UGasX.name()),
        ("u_z", GasToDem::UGasZ.name()),
    ] {
        if let Some(b) = blocks.get(key) {
            if b.causality == modeldescription::Causality::Output {
                let mut v = vec![0.0; b.len];
                u.get_real(&b.vrs(), &mut v).map_err(|x| e(&x))?;
                f.push((name.into(), v));
            }
        }
    }
    for u in units.iter_mut() {
        let _ = u.terminate();
    }
    Ok((wall, f))
}

/// The scene with every temperature (gas, inflows, nozzles, particles, fixed walls) at the
/// gas's initial temperature.
pub fn isothermal(base: &Scene) -> Scene {
    let mut s = base.clone();
    let t0 = s.gas.temperature;
    s.particles.temperature = t0;
    for n in s.gas.nozzles.iter_mut() {
        n.temperature = t0;
        n.temperature_after = t0;
    }
    let b = &mut s.gas.boundaries;
    for face in [
        &mut b.x_min,
        &mut b.x_max,
        &mut b.y_min,
        &mut b.y_max,
        &mut b.z_min,
        &mut b.z_max,
    ] {
        match face {
            Boundary::Inflow { temperature, .. } => *temperature = t0,
            Boundary::NoSlip { thermal } | Boundary::FreeSlip { thermal } => {
                *thermal = crate::scene::Thermal::Adiabatic
            }
            _ => {}
        }
    }
    s.name = format!("{} (isothermal)", base.name);
    s
}

/// Scene A of the seed reduced for the bench: the first 25 x 25 x 25 spheres of the packed bed
/// in a 0.1 m x 0.1 m x 0.2 m channel (5 x 5 x 50 cells, as Scene A's cells), 20 fluid steps.
pub fn reduced_scene_a() -> Result<Scene, String> {
    let mut s = crate::presets::load("scene_a").map_err(|e| e.to_string())?;
    s.domain.lz = 0.2;
    s.domain.cells = [5, 5, 50];
    if let Bed::CubicLattice { count, .. } = &mut s.particles.bed {
        count[2] = 25;
    }
    s.time.t_end = 20.0 * s.time.dt_fluid;
    s.output.snapshot_times.clear();
    s.name = "scene_a (reduced: 25 x 25 x 25 spheres)".into();
    s.validate("(bench skips)").map_err(|e| e.to_string())?;
    Ok(s)
}

/// DEM substeps per fluid step that resolve the contacts of `scene`'s particles were they free
/// (dt_DEM <= t_c/10, the seed's rule).
pub fn contact_substeps(scene: &Scene) -> usize {
    crate::dem::tenth_tc_substeps(scene).unwrap_or(scene.time.dem_substeps)
}

/// Time `full` and `skip` alternately, best of `reps`; returns (full, skip) with the results of
/// the last repetition.
fn pair(
    reps: usize,
    mut full: impl FnMut() -> Result<(f64, Fields), String>,
    mut skip: impl FnMut() -> Result<(f64, Fields), String>,
) -> Result<(Timed, Timed), String> {
    let (mut bf, mut bs) = (f64::INFINITY, f64::INFINITY);
    let (mut ff, mut fs) = (Fields::new(), Fields::new());
    for _ in 0..reps.max(1) {
        let (t, f) = full()?;
        bf = bf.min(t);
        ff = f;
        let (t, f) = skip()?;
        bs = bs.min(t);
        fs = f;
    }
    Ok(((bf, ff), (bs, fs)))
}

/// Run every skip against its full model (SCENE: a scene with moving particles and a jet, the
/// tiny test scene by default), print the table and write `skips.csv` into `out`.
pub fn bench(
    scene: &str,
    t_end: Option<f64>,
    reps: usize,
    out: &Path,
) -> Result<Vec<SkipRow>, String> {
    if std::env::var("RAYON_NUM_THREADS").is_err() {
        std::env::set_var("RAYON_NUM_THREADS", "1");
    }
    let mut base = crate::presets::load(scene).map_err(|e| e.to_string())?;
    if let Some(t) = t_end {
        base.time.t_end = t;
    }
    base.output.snapshot_times.clear();
    let t0 = base.gas.temperature;
    println!(
        "skips on `{}` to t = {} s (and a reduced Scene A), in process, best of {reps}, RAYON_NUM_THREADS={}",
        base.name,
        base.time.t_end,
        std::env::var("RAYON_NUM_THREADS").unwrap_or_default()
    );
    let mut rows = Vec::new();

    // Fixed particles.
    let a = reduced_scene_a()?;
    let mut a_full = a.clone();
    a_full.time.dem_substeps = contact_substeps(&a);
    a_full.particles.skips.fixed_particles = false;
    let ((ft, ff), (st, sf)) = pair(
        reps,
        || coupled(&a_full, "fixed-full"),
        || coupled(&a, "fixed"),
    )?;
    rows.push(SkipRow {
        skip: "fixed particles",
        scene: format!(
            "{} (full: contacts, motion, {} DEM steps per fluid step)",
            a.name, a_full.time.dem_substeps
        ),
        full_s: ft,
        skip_s: st,
        fields: compare(
            &sf,
            &ff,
            &["porosity", "T_gas", "T_solid"],
            a.gas.temperature,
        ),
        exact: true,
        note: "no contacts, no motion, kernel stencils mapped once",
    });

    // Energy off in an isothermal scene.
    let iso = isothermal(&base);
    let mut iso_off = iso.clone();
    iso_off.gas.energy = false;
    let ((ft, ff), (st, sf)) = pair(
        reps,
        || coupled(&iso, "energy-on"),
        || coupled(&iso_off, "energy-off"),
    )?;
    rows.push(SkipRow {
        skip: "energy off (isothermal)",
        scene: iso.name.clone(),
        full_s: ft,
        skip_s: st,
        fields: compare(&sf, &ff, &["porosity", "u_x", "u_z", "T_gas"], t0),
        exact: true,
        note: "no energy equation",
    });

    // Constant density (no equation of state), isothermal, energy off in both.
    let mut cd = iso_off.clone();
    cd.gas.model = FluidModel::ConstantDensity;
    cd.gas.density = Some(iso_off.gas_density(t0));
    cd.name = format!("{} (constant density)", iso.name);
    let ((ft, ff), (st, sf)) = pair(
        reps,
        || coupled(&iso_off, "ideal"),
        || coupled(&cd, "constant-density"),
    )?;
    rows.push(SkipRow {
        skip: "constant density",
        scene: format!("{}, energy off", iso.name),
        full_s: ft,
        skip_s: st,
        fields: compare(&sf, &ff, &["porosity", "u_x", "u_z"], t0),
        exact: false,
        note: "no equation of state: the pressure equation is a pure constraint",
    });

    // DEM alone, gas alone, against the coupled scene.
    let ((ft, ff), (st, sf)) = pair(
        reps,
        || coupled(&base, "coupled"),
        || standalone(&base, "dem", "dem-alone"),
    )?;
    rows.push(SkipRow {
        skip: "DEM alone, gas fields prescribed",
        scene: base.name.clone(),
        full_s: ft,
        skip_s: st,
        fields: compare(&sf, &ff, &["porosity"], t0),
        exact: false,
        note: "gas fields held at the gas's initial ones",
    });
    let full_coupled = (ft, ff);
    let mut best = f64::INFINITY;
    let mut gf = Fields::new();
    for _ in 0..reps.max(1) {
        let (t, f) = standalone(&base, "gas", "gas-alone")?;
        best = best.min(t);
        gf = f;
    }
    rows.push(SkipRow {
        skip: "gas alone, porosity fixed",
        scene: base.name.clone(),
        full_s: full_coupled.0,
        skip_s: best,
        fields: compare(&gf, &full_coupled.1, &["u_x", "u_z", "T_gas"], t0),
        exact: false,
        note: "porosity, drag and heat fields held at the DEM's initial ones",
    });

    // Neighbour rebuilds only after half the skin.
    let ((ft, ff), (st, sf)) = pair(
        reps,
        || {
            let mut every = base.clone();
            every.particles.skips.half_skin_rebuild = false;
            coupled(&every, "rebuild-every")
        },
        || coupled(&base, "rebuild-half-skin"),
    )?;
    rows.push(SkipRow {
        skip: "neighbour rebuild at half skin",
        scene: format!("{} (full: rebuilt every DEM step)", base.name),
        full_s: ft,
        skip_s: st,
        fields: compare(&sf, &ff, &["porosity", "u_x", "u_z", "T_gas"], t0),
        exact: false,
        note: "same contact set; the re-sort changes the order of the force sums (round-off)",
    });

    print_table(&rows);
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let f = out.join("skips.csv");
    std::fs::write(&f, csv(&rows)).map_err(|e| format!("{}: {e}", f.display()))?;
    println!("wrote {}", f.display());
    Ok(rows)
}

/// The table as printed.
pub fn print_table(rows: &[SkipRow]) {
    println!(
        "{:<33} {:>9} {:>9} {:>8} {:>8}  {:<10} difference (relative L2 / max abs per field)",
        "skip", "full [s]", "skip [s]", "saved", "speedup", "exact?"
    );
    for r in rows {
        let diff: Vec<String> = r
            .fields
            .iter()
            .map(|(n, rel, max)| format!("{n} {rel:.1e}/{max:.1e}"))
            .collect();
        println!(
            "{:<33} {:>9.3} {:>9.3} {:>7.1}% {:>7.2}x  {:<10} {}",
            r.skip,
            r.full_s,
            r.skip_s,
            r.saved_percent(),
            r.full_s / r.skip_s,
            if r.exact { "exact" } else { "approx." },
            diff.join(", ")
        );
    }
}

/// `skips.csv`.
pub fn csv(rows: &[SkipRow]) -> String {
    let mut s = String::from(
        "skip,scene,full_s,skip_s,saved_percent,speedup,exact,max_relative_l2,fields,note\n",
    );
    for r in rows {
        let fields: Vec<String> = r
            .fields
            .iter()
            .map(|(n, rel, max)| format!("{n} {rel:.3e} / {max:.3e}"))
            .collect();
        let _ = writeln!(
            s,
            "{},{},{:.4},{:.4},{:.1},{:.2},{},{:.3e},{},{}",
            r.skip,
            r.scene.replace(',', ";"),
            r.full_s,
            r.skip_s,
            r.saved_percent(),
            r.full_s / r.skip_s,
            r.exact,
            r.difference(),
            fields.join("; "),
            r.note.replace(',', ";")
        );
    }
    s
}

/// The scene of `hotbed bench skips` without SCENE: the tiny test scene of this checkout.
pub const DEFAULT_SCENE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/tiny.toml");
