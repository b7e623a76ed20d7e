//! `hotbed bench precision SCENE`: work-precision diagrams. Every setting of a sweep is run
//! once; its wall time (the stepping loop, in process) goes on x, its error on y, log-log, one
//! curve per family of settings, with the Pareto front (no other run both cheaper and at least as
//! accurate) marked. Written as `<scene>.csv`, `<scene>.png` and `<scene>.txt` (the cheapest
//! setting within 1 % and within 0.1 % for every error measure).
//!
//! * **Scene A** (a scene whose bed is a fixed cubic lattice: the packed bed of seed Section 4)
//!   is reduced ([`SceneAReduction`]: a column of 5 x 5 spheres, one cell across, 50 layers, to
//!   t = 1.2 s; the channel keeps the preset's length per bed length) and compared with the
//!   Schumann solution ([`crate::analysis::schumann`]) for theta = (T - T_0)/(T_in - T_0) of the
//!   particles and of the fluid, rms and max over the cell layers inside the bed, the largest
//!   over the snapshot times t_end/3, 2 t_end/3 and t_end. The analytic bed has the lattice's
//!   porosity and Gunn's h at the superficial inflow velocity, as `summary.json` uses. Families:
//!   cell size (TVD and first-order upwind convection), fluid step, macro step, kernel width, and
//!   cell size and fluid step refined together.
//! * **Scene B** (any other scene: a bubbling bed, run at a short `t_end`) is compared with a
//!   reference run of the same scene (iterative IQN-ILS, h = dt_fluid, tolerance 1e-8): Jacobi
//!   and both Gauss-Seidel orders with and without extrapolation, and the iterative scheme with
//!   constant, Aitken and IQN-ILS relaxation (tolerance 1e-5), each at h = 1, 2, 4, 8 dt_fluid.
//!   Errors: relative L2 over the cells of the solids fraction 1 - eps and of T_gas - T_0, the
//!   relative error of the bubble's diameter and of its mean temperature excess over the
//!   background gas (`report::bubble_values`; a bubble the reference has and the run misses counts
//!   as 100 %), the largest over t_end/2, 3 t_end/4 and t_end.

use crate::analysis::schumann::PackedBed;
use crate::plot::{Series, SeriesStyle, WorkPrecisionPanel};
use crate::report;
use crate::run::{run_scene, Frame, Record, RunOptions};
use crate::scene::{Bed, Convection, Scene};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Error bounds the summary names the cheapest setting for.
pub const BOUNDS: [f64; 2] = [0.01, 0.001];

/// One error measure of a sweep.
#[derive(Clone, Debug)]
pub struct Metric {
    /// CSV column.
    pub key: &'static str,
    /// Panel title.
    pub label: &'static str,
}

/// One run of a sweep.
#[derive(Clone, Debug)]
pub struct Sample {
    /// The curve it belongs to.
    pub family: String,
    /// What was set, in words.
    pub label: String,
    /// The settings as CSV columns (the same keys in every sample of a sweep).
    pub params: Vec<(&'static str, String)>,
    pub wall_seconds: f64,
    /// One per [`Sweep::metrics`]; NaN when the run failed.
    pub errors: Vec<f64>,
    /// Why the run failed.
    pub failure: Option<String>,
}

/// A whole sweep: what was compared against what, and every run.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// File stem of the outputs.
    pub name: String,
    pub title: String,
    /// The reduction and the reference, in words (printed, and the CSV's first line).
    pub note: String,
    pub metrics: Vec<Metric>,
    pub samples: Vec<Sample>,
}

/// Indices of the Pareto-optimal points of (cost, error): no other point has a cost and an
/// error both at most its own with one of them smaller. Points with a non-finite coordinate are
/// never on the front; of equal points only one is. Sorted by cost (errors then decrease).
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<usize> {
    let mut idx: Vec<usize> = (0..points.len())
        .filter(|&i| points[i].0.is_finite() && points[i].1.is_finite())
        .collect();
    idx.sort_by(|&a, &b| {
        points[a]
            .0
            .total_cmp(&points[b].0)
            .then(points[a].1.total_cmp(&points[b].1))
    });
    let mut best = f64::INFINITY;
    let mut front = Vec::new();
    for i in idx {
        if points[i].1 < best {
            best = points[i].1;
            front.push(i);
        }
    }
    front
}

/// The cheapest sample whose error `m` is at most `bound`.
pub fn cheapest_within(sweep: &Sweep, m: usize, bound: f64) -> Option<&Sample> {
    sweep
        .samples
        .iter()
        .filter(|s| s.failure.is_none() && s.errors[m] <= bound)
        .min_by(|a, b| a.wall_seconds.total_cmp(&b.wall_seconds))
}

fn options(t_end: f64) -> RunOptions {
    RunOptions {
        out_dir: Some(
            std::env::temp_dir().join(format!("hotbed-precision-{}", std::process::id())),
        ),
        in_process: true,
        quiet: true,
        no_output: true,
        no_checkpoints: true,
        t_end: Some(t_end),
        ..Default::default()
    }
}

/// Run a scene; the record or why it failed.
fn run(scene: &Scene) -> Result<Record, String> {
    let r = run_scene(scene, &options(scene.time.t_end)).map_err(|e| e.to_string());
    let _ = std::fs::remove_dir_all(options(0.0).out_dir.unwrap_or_default());
    r
}

/// Run a scene `repeats` times (at least once): the first record with the smallest wall time
/// (the runs are deterministic, so only the time differs).
fn run_best_of(scene: &Scene, repeats: usize) -> Result<Record, String> {
    let mut best = run(scene)?;
    for _ in 1..repeats {
        let w = run(scene)?.wall_seconds;
        best.wall_seconds = best.wall_seconds.min(w);
    }
    Ok(best)
}

// ------------------------------------------------------------------------------------------
// Scene A

/// How Scene A is cut down for the sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneAReduction {
    /// Spheres across the channel along x and y (the channel is cut to that width).
    pub cross: usize,
    /// Lattice layers along the flow (the channel keeps its length per bed length).
    pub layers: usize,
    /// Simulated time \[s\].
    pub t_end: f64,
}

impl Default for SceneAReduction {
    fn default() -> Self {
        SceneAReduction {
            cross: 5,
            layers: 50,
            t_end: 1.2,
        }
    }
}

/// Whether `scene` is a Scene A (fixed particles on a cubic lattice).
pub fn is_packed_bed(scene: &Scene) -> bool {
    scene.particles.fixed && matches!(scene.particles.bed, Bed::CubicLattice { .. })
}

/// Scene A cut down as `r` says: the same properties, spacing, inflow and cell size; fewer
/// spheres, a shorter channel, snapshots at t_end/3, 2 t_end/3, t_end, no VTK.
pub fn reduce_scene_a(scene: &Scene, r: &SceneAReduction) -> Result<Scene, String> {
    let mut s = scene.clone();
    let Bed::CubicLattice {
        count,
        spacing,
        origin,
    } = &mut s.particles.bed
    else {
        return Err(format!("scene `{}` is not a cubic-lattice bed", scene.name));
    };
    let sp = *spacing;
    let old = *count;
    if r.cross == 0 || r.layers == 0 || r.cross > old[0] || r.cross > old[1] || r.layers > old[2] {
        return Err(format!(
            "a reduction to {0} x {0} x {1} spheres must be within the scene's {2:?}",
            r.cross, r.layers, old
        ));
    }
    *count = [r.cross, r.cross, r.layers];
    let origin = *origin;
    let d = &mut s.domain;
    let per_z = d.lz / (old[2] as f64 * sp);
    for (a, size) in [&mut d.lx, &mut d.ly].into_iter().enumerate() {
        let cells = d.cells[a] as f64 * r.cross as f64 / old[a] as f64;
        d.cells[a] = (cells.round() as usize).max(1);
        *size = origin[a] + r.cross as f64 * sp;
    }
    d.cells[2] = ((d.cells[2] as f64 * r.layers as f64 / old[2] as f64).round() as usize).max(1);
    d.lz = per_z * r.layers as f64 * sp;
    s.time.t_end = r.t_end;
    s.output.snapshot_times = vec![r.t_end / 3.0, 2.0 * r.t_end / 3.0, r.t_end];
    s.output.vtk_interval = 0.0;
    s.output.series_interval = r.t_end / 12.0;
    s.name = format!("{}_reduced", scene.name);
    s.validate("(precision reduction)")
        .map_err(|e| e.to_string())?;
    Ok(s)
}

/// The analytic bed of a Scene A: the lattice's porosity (solid volume over the bed's box) and
/// Gunn's h at the superficial inflow velocity; with (T_0, T_in, bed start, bed end) \[K, m\].
pub fn schumann_bed(scene: &Scene) -> Result<(PackedBed, [f64; 4]), String> {
    let Bed::CubicLattice {
        count,
        spacing,
        origin,
    } = &scene.particles.bed
    else {
        return Err("not a cubic-lattice bed".into());
    };
    let (t_in, u_sup) = scene.inflow().ok_or("Scene A needs an inflow at z_min")?;
    let d = scene.particles.diameter;
    let n = (count[0] * count[1] * count[2]) as f64;
    let lz = count[2] as f64 * spacing;
    let box_volume = scene.domain.lx * scene.domain.ly * lz;
    let eps = 1.0 - n * std::f64::consts::PI * d.powi(3) / 6.0 / box_volume;
    let t0 = scene.particles.temperature;
    let bed = report::packed_bed(scene, eps, u_sup);
    bed.validate().map_err(|e| e.to_string())?;
    Ok((bed, [t0, t_in, origin[2], origin[2] + lz]))
}

/// Scene A errors of one frame against Schumann: [rms theta_p, max theta_p, rms theta_f,
/// max theta_f] over the cell layers whose centre lies inside the bed.
pub fn scene_a_errors(scene: &Scene, frame: &Frame) -> Result<[f64; 4], String> {
    let (bed, [t0, t_in, z0, z1]) = schumann_bed(scene)?;
    let grid = scene.domain.grid();
    let dz = grid.dx()[2];
    let (mut sp, mut mp, mut sf, mut mf, mut n) = (0.0, 0.0f64, 0.0, 0.0f64, 0.0);
    for k in 0..grid.n[2] {
        let zc = (k as f64 + 0.5) * dz;
        if zc <= z0 || zc >= z1 {
            continue;
        }
        let z = zc - z0;
        let p = (crate::report::layer_mean(&grid, &frame.t_solid, k) - t0) / (t_in - t0);
        let f = (crate::report::layer_mean(&grid, &frame.t_gas, k) - t0) / (t_in - t0);
        let ep = p - bed.solid_theta(z, frame.t);
        let ef = f - bed.fluid_theta(z, frame.t);
        if !(ep.is_finite() && ef.is_finite()) {
            return Err(format!(
                "layer {k} at t = {} s has no particle or gas temperature",
                frame.t
            ));
        }
        sp += ep * ep;
        sf += ef * ef;
        mp = mp.max(ep.abs());
        mf = mf.max(ef.abs());
        n += 1.0;
    }
    if n == 0.0 {
        return Err("no cell layer inside the bed".into());
    }
    Ok([(sp / n).sqrt(), mp, (sf / n).sqrt(), mf])
}

/// One Scene A setting.
#[derive(Clone, Debug)]
struct ASetting {
    family: &'static str,
    /// Cell size along the flow as a fraction of the scene's.
    refine: f64,
    /// Fluid step as a fraction of the scene's.
    dt_factor: f64,
    /// Macro step in fluid steps.
    m: usize,
    /// Kernel half-width in cells (None: the scene's, widened to cover one lattice spacing).
    kernel: Option<f64>,
    convection: Convection,
}

/// The scene of a setting, its label and its CSV columns.
fn configure_a(base: &Scene, st: &ASetting) -> (Scene, String, Vec<(&'static str, String)>) {
    let mut s = base.clone();
    let dz0 = base.domain.lz / base.domain.cells[2] as f64;
    s.domain.cells[2] = (base.domain.cells[2] as f64 / st.refine).round() as usize;
    let dz = s.domain.lz / s.domain.cells[2] as f64;
    let Bed::CubicLattice { spacing, .. } = base.particles.bed else {
        unreachable!("checked by the caller")
    };
    // A hat narrower than the lattice spacing leaves cells without particles.
    let kernel = st
        .kernel
        .unwrap_or_else(|| base.particles.kernel_width.max(spacing / dz));
    s.particles.kernel_width = kernel;
    s.time.dt_fluid = base.time.dt_fluid * st.dt_factor;
    s.coupling.macro_step = Some(s.time.dt_fluid * st.m as f64);
    s.gas.convection = st.convection;
    let conv = match st.convection {
        Convection::Tvd => "tvd",
        Convection::Upwind => "upwind",
    };
    let label = format!(
        "dz {:.3} mm, dt {:.3e} s, h {} dt, kernel {kernel:.2}, {conv}",
        dz * 1e3,
        s.time.dt_fluid,
        st.m
    );
    let params = vec![
        ("cells_z", s.domain.cells[2].to_string()),
        ("dz_m", format!("{dz:.6e}")),
        ("dz_over_scene", format!("{:.4}", dz / dz0)),
        ("dt_fluid_s", format!("{:.6e}", s.time.dt_fluid)),
        ("h_over_dt", st.m.to_string()),
        ("kernel_width", format!("{kernel:.3}")),
        ("convection", conv.into()),
    ];
    (s, label, params)
}

/// Run one setting (best wall time of `repeats`), or reuse the sample of the same setting in
/// `done` (the scene's own setting belongs to several families).
fn run_scene_a(
    base: &Scene,
    st: &ASetting,
    metrics: usize,
    repeats: usize,
    done: &[Sample],
) -> Sample {
    let (s, label, params) = configure_a(base, st);
    if let Some(x) = done.iter().find(|x| x.label == label) {
        return Sample {
            family: st.family.into(),
            ..x.clone()
        };
    }
    let result = run_best_of(&s, repeats).and_then(|rec| {
        if rec.frames.len() != s.output.snapshot_times.len() {
            return Err(format!(
                "{} of {} snapshots",
                rec.frames.len(),
                s.output.snapshot_times.len()
            ));
        }
        let mut worst = [0.0f64; 4];
        for f in &rec.frames {
            let e = scene_a_errors(&s, f)?;
            for (w, v) in worst.iter_mut().zip(e) {
                *w = w.max(v);
            }
        }
        Ok((rec.wall_seconds, worst.to_vec()))
    });
    sample(st.family, label, params, result, metrics)
}

fn sample(
    family: &str,
    label: String,
    params: Vec<(&'static str, String)>,
    result: Result<(f64, Vec<f64>), String>,
    metrics: usize,
) -> Sample {
    match result {
        Ok((wall, errors)) => Sample {
            family: family.into(),
            label,
            params,
            wall_seconds: wall,
            errors,
            failure: None,
        },
        Err(e) => Sample {
            family: family.into(),
            label,
            params,
            wall_seconds: f64::NAN,
            errors: vec![f64::NAN; metrics],
            failure: Some(e),
        },
    }
}

/// The Scene A sweep (see the module doc), each wall time the best of `repeats` runs, reported
/// as it goes when `verbose`.
pub fn scene_a_sweep(
    scene: &Scene,
    r: &SceneAReduction,
    repeats: usize,
    verbose: bool,
) -> Result<Sweep, String> {
    let base = reduce_scene_a(scene, r)?;
    let (bed, _) = schumann_bed(&base)?;
    let metrics = vec![
        Metric {
            key: "rms_theta_p",
            label: "particle theta, rms over the bed",
        },
        Metric {
            key: "max_theta_p",
            label: "particle theta, max over the bed",
        },
        Metric {
            key: "rms_theta_f",
            label: "fluid theta, rms over the bed",
        },
        Metric {
            key: "max_theta_f",
            label: "fluid theta, max over the bed",
        },
    ];
    let g = base.domain.grid();
    let note = format!(
        "Scene A `{}` reduced: {} x {} x {} spheres (one {}x{} cell cross-section), channel {:.3} m, \
         {} cells along z, t_end {} s, dt_fluid {} s; against Schumann (eps {:.5} from the \
         lattice, Gunn h {:.1} W/(m2 K), 0.1 m/s read as superficial); errors in theta, the \
         largest over t = {:?} s",
        scene.name,
        r.cross,
        r.cross,
        r.layers,
        g.n[0],
        g.n[1],
        base.domain.lz,
        g.n[2],
        base.time.t_end,
        base.time.dt_fluid,
        bed.eps,
        bed.h,
        base.output.snapshot_times,
    );
    if verbose {
        println!("{note}");
    }
    let a = |family, refine, dt_factor, m, kernel, convection| ASetting {
        family,
        refine,
        dt_factor,
        m,
        kernel,
        convection,
    };
    use Convection::{Tvd, Upwind};
    // Cells along the flow from 4 to 1 lattice spacings (a cell may not be smaller than a
    // particle, so the scene's one spacing is the finest).
    let refine = [4.0, 3.0, 2.0, 1.5, 1.0];
    let mut settings = Vec::new();
    for &f in &refine {
        settings.push(a("cell size, TVD", f, 1.0, 1, None, Tvd));
    }
    for &f in &refine {
        settings.push(a("cell size, first-order upwind", f, 1.0, 1, None, Upwind));
    }
    for f in [4.0, 2.0, 1.0, 0.5, 0.25] {
        settings.push(a("fluid step", 1.0, f, 1, None, Tvd));
    }
    for m in [1, 2, 4, 8, 16] {
        settings.push(a("macro step", 1.0, 1.0, m, None, Tvd));
    }
    for k in [0.5, 1.0, 1.5, 2.0, 3.0] {
        settings.push(a("kernel width", 1.0, 1.0, 1, Some(k), Tvd));
    }
    for &f in &refine {
        settings.push(a("cell size and fluid step together", f, f, 1, None, Tvd));
    }
    let mut samples: Vec<Sample> = Vec::new();
    for st in &settings {
        let s = run_scene_a(&base, st, metrics.len(), repeats, &samples);
        if verbose {
            print_sample(&s);
        }
        samples.push(s);
    }
    Ok(Sweep {
        name: scene.name.clone(),
        title: format!(
            "Scene A (reduced, {} layers, t = {} s) against Schumann",
            r.layers, r.t_end
        ),
        note,
        metrics,
        samples,
    })
}

// ------------------------------------------------------------------------------------------
// Scene B

/// One coupling setting of the Scene B sweep.
#[derive(Clone, Debug)]
struct BSetting {
    family: String,
    scheme: &'static str,
    extrapolate: bool,
    relaxation: Option<&'static str>,
}

/// The families of the Scene B sweep: every scheme, the explicit ones with and without
/// extrapolation, the iterative one with each relaxation.
fn b_settings() -> Vec<BSetting> {
    let mut v = Vec::new();
    for scheme in ["jacobi", "gauss_seidel_dem_first", "gauss_seidel_gas_first"] {
        for extrapolate in [false, true] {
            v.push(BSetting {
                family: if extrapolate {
                    format!("{scheme} + extrapolation")
                } else {
                    scheme.to_string()
                },
                scheme,
                extrapolate,
                relaxation: None,
            });
        }
    }
    for relax in ["constant", "aitken", "iqn_ils"] {
        v.push(BSetting {
            family: format!("iterative, {relax}"),
            scheme: "iterative",
            extrapolate: false,
            relaxation: Some(relax),
        });
    }
    v
}

/// Scene B errors of one frame against the reference frame: [solids fraction, T_gas,
/// bubble diameter, bubble temperature], NaN where neither has a bubble.
pub fn scene_b_errors(scene: &Scene, frame: &Frame, reference: &Frame) -> [f64; 4] {
    let t0 = scene.gas.temperature;
    let solids = |f: &Frame| f.porosity.iter().map(|e| 1.0 - e).collect::<Vec<_>>();
    let excess = |f: &Frame| f.t_gas.iter().map(|t| t - t0).collect::<Vec<_>>();
    let e_solids = rel_l2(&solids(frame), &solids(reference));
    let e_gas = rel_l2(&excess(frame), &excess(reference));
    let grid = scene.domain.grid();
    let noz = report::nozzle_exit(scene);
    let b = report::bubble_values(&grid, &frame.porosity, &frame.t_gas, noz);
    let br = report::bubble_values(&grid, &reference.porosity, &reference.t_gas, noz);
    let t_bg = scene.inflow().map(|x| x.0).unwrap_or(t0);
    let (e_d, e_t) = match (b[0] > 0.5, br[0] > 0.5) {
        (_, false) => (f64::NAN, f64::NAN),
        (false, true) => (1.0, 1.0),
        (true, true) => (
            ((b[1] - br[1]) / br[1]).abs(),
            ((b[4] - br[4]) / (br[4] - t_bg)).abs(),
        ),
    };
    [e_solids, e_gas, e_d, e_t]
}

/// Relative L2 difference of a field.
pub fn rel_l2(a: &[f64], b: &[f64]) -> f64 {
    let num: f64 = a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum();
    let den: f64 = b.iter().map(|y| y * y).sum();
    (num / den.max(1e-300)).sqrt()
}

/// Macro steps of the Scene B sweep, in fluid steps.
pub const B_MACRO_STEPS: [usize; 4] = [1, 2, 4, 8];

/// The Scene B sweep (see the module doc) to `t_end`, reported as it goes when `verbose`: the
/// families named in `families` (all when empty) at the macro steps `macro_steps` (in fluid
/// steps; [`B_MACRO_STEPS`] for the bench).
pub fn scene_b_sweep(
    scene: &Scene,
    t_end: f64,
    families: &[&str],
    macro_steps: &[usize],
    verbose: bool,
) -> Result<Sweep, String> {
    // Every run starts from the same bed: the scene's (prepared) bed, saved once. (A prepared
    // bed is keyed on the coupling it was fluidised with: each scheme would otherwise start from
    // its own bed, and the reference would fluidise iteratively.)
    let resources = crate::export::dem_resources(scene).map_err(|e| e.to_string())?;
    let bed_dir = tempfile::tempdir().map_err(|e| format!("temporary folder: {e}"))?;
    let mut base = scene.clone();
    if let Some((_, bytes)) = resources
        .iter()
        .find(|(name, _)| name == crate::dem::BED_RESOURCE)
    {
        let path = bed_dir.path().join("bed.dat");
        std::fs::write(&path, bytes).map_err(|e| format!("{}: {e}", path.display()))?;
        base.particles.bed = Bed::File {
            path: path.display().to_string(),
        };
        base.preparation = None;
    }
    base.time.t_end = t_end;
    base.output.snapshot_times = vec![0.5 * t_end, 0.75 * t_end, t_end];
    base.output.vtk_interval = 0.0;
    let dt = base.time.dt_fluid;
    let mut reference = base.clone();
    reference.coupling.scheme = "iterative".into();
    reference.coupling.relaxation = "iqn_ils".into();
    reference.coupling.tolerance = 1e-8;
    reference.coupling.max_iterations = 30;
    reference.coupling.macro_step = Some(dt);
    reference.coupling.extrapolate = false;
    let rec = run(&reference).map_err(|e| format!("reference run: {e}"))?;
    let ref_frames = rec.frames;
    if ref_frames.len() != base.output.snapshot_times.len() {
        return Err("the reference run recorded too few snapshots".into());
    }
    let it = &rec.coupling_iterations;
    let note = format!(
        "Scene B `{}` ({}) to t_end {t_end} s, dt_fluid {dt} s; reference: iterative IQN-ILS, \
         h = dt_fluid, tolerance 1e-8, at most 30 iterations ({:.2} iterations per step, at most {}, \
         {:.1} s); errors: relative L2 of 1 - eps and of T_gas - {} K over the cells, relative \
         bubble diameter and bubble T excess over {} K, the largest over t = {:?} s",
        scene.name,
        scene.description,
        it.iter().sum::<usize>() as f64 / it.len().max(1) as f64,
        it.iter().max().unwrap_or(&0),
        rec.wall_seconds,
        base.gas.temperature,
        base.inflow()
            .map(|x| x.0)
            .unwrap_or(base.gas.temperature),
        base.output.snapshot_times,
    );
    if verbose {
        println!("{note}");
    }
    let metrics = vec![
        Metric {
            key: "err_solids_fraction",
            label: "solids fraction 1 - eps (rel. L2)",
        },
        Metric {
            key: "err_T_gas",
            label: "gas temperature excess (rel. L2)",
        },
        Metric {
            key: "err_bubble_diameter",
            label: "bubble diameter (relative)",
        },
        Metric {
            key: "err_bubble_T",
            label: "bubble temperature excess (relative)",
        },
    ];
    let mut samples = Vec::new();
    let chosen = b_settings()
        .into_iter()
        .filter(|st| families.is_empty() || families.contains(&st.family.as_str()));
    for st in chosen {
        for &m in macro_steps {
            let mut s = base.clone();
            s.coupling.scheme = st.scheme.into();
            s.coupling.extrapolate = st.extrapolate;
            s.coupling.macro_step = Some(dt * m as f64);
            if let Some(r) = st.relaxation {
                s.coupling.relaxation = r.into();
                s.coupling.tolerance = 1e-5;
            }
            let mut iters = f64::NAN;
            let result = run(&s).and_then(|rec| {
                if rec.frames.len() != ref_frames.len() {
                    return Err("too few snapshots".into());
                }
                let it = &rec.coupling_iterations;
                iters = it.iter().sum::<usize>() as f64 / it.len().max(1) as f64;
                let mut worst = [f64::NAN; 4];
                for (f, fr) in rec.frames.iter().zip(&ref_frames) {
                    for (w, v) in worst.iter_mut().zip(scene_b_errors(&s, f, fr)) {
                        // NaN (no bubble in either) does not count
                        *w = w.max(v);
                    }
                }
                Ok((rec.wall_seconds, worst.to_vec()))
            });
            let params = vec![
                ("scheme", st.scheme.to_string()),
                ("extrapolate", st.extrapolate.to_string()),
                ("relaxation", st.relaxation.unwrap_or("").to_string()),
                ("h_over_dt", m.to_string()),
                ("h_s", format!("{:.6e}", dt * m as f64)),
                ("mean_iterations", format!("{iters:.3}")),
            ];
            let label = format!("{}, h = {m} dt", st.family);
            let smp = sample(&st.family, label, params, result, metrics.len());
            if verbose {
                print_sample(&smp);
            }
            samples.push(smp);
        }
    }
    Ok(Sweep {
        name: scene.name.clone(),
        title: format!(
            "Scene B `{}` to t = {t_end} s against a reference (IQN-ILS, h = dt, tol 1e-8)",
            scene.name
        ),
        note,
        metrics,
        samples,
    })
}

// ------------------------------------------------------------------------------------------
// Output

fn print_sample(s: &Sample) {
    match &s.failure {
        None => {
            let e: Vec<String> = s.errors.iter().map(|e| format!("{e:.3e}")).collect();
            println!(
                "  {:<62} {:>8.3} s  {}",
                s.label,
                s.wall_seconds,
                e.join(" ")
            );
        }
        Some(f) => println!("  {:<62} failed: {f}", s.label),
    }
}

/// The cheapest-setting statements, one line per metric and bound.
pub fn summary(sweep: &Sweep) -> String {
    let mut out = String::new();
    for (m, metric) in sweep.metrics.iter().enumerate() {
        for b in BOUNDS {
            let pct = format!("{} %", b * 100.0);
            let _ = match cheapest_within(sweep, m, b) {
                Some(s) => writeln!(
                    out,
                    "{}: cheapest within {pct}: {} ({:.3} s, error {:.2e})",
                    metric.label, s.label, s.wall_seconds, s.errors[m]
                ),
                None => {
                    let best = sweep
                        .samples
                        .iter()
                        .filter(|s| s.failure.is_none())
                        .map(|s| s.errors[m])
                        .fold(f64::INFINITY, f64::min);
                    writeln!(
                        out,
                        "{}: nothing within {pct} (smallest error {best:.2e})",
                        metric.label
                    )
                }
            };
        }
    }
    out
}

/// The CSV: a `#` line with the note, a header, one row per sample (with `on_front_<metric>`).
pub fn csv(sweep: &Sweep) -> String {
    let fronts: Vec<Vec<usize>> = (0..sweep.metrics.len())
        .map(|m| pareto_front(&points(sweep, m)))
        .collect();
    let mut out = format!("# {}\n", sweep.note.replace('\n', " "));
    let mut head = vec!["family".to_string(), "label".to_string()];
    if let Some(s) = sweep.samples.first() {
        head.extend(s.params.iter().map(|p| p.0.to_string()));
    }
    head.push("wall_s".into());
    head.extend(sweep.metrics.iter().map(|m| m.key.to_string()));
    head.extend(sweep.metrics.iter().map(|m| format!("on_front_{}", m.key)));
    head.push("failure".into());
    out += &head.join(",");
    out.push('\n');
    let q = |s: &str| format!("\"{}\"", s.replace('"', "'"));
    for (i, s) in sweep.samples.iter().enumerate() {
        let mut row = vec![q(&s.family), q(&s.label)];
        row.extend(s.params.iter().map(|p| q(&p.1)));
        row.push(format!("{:.4}", s.wall_seconds));
        row.extend(s.errors.iter().map(|e| format!("{e:.6e}")));
        row.extend(fronts.iter().map(|f| (f.contains(&i) as u8).to_string()));
        row.push(q(s.failure.as_deref().unwrap_or("")));
        out += &row.join(",");
        out.push('\n');
    }
    out
}

/// (wall time, error `m`) of every sample; failed runs are NaN.
fn points(sweep: &Sweep, m: usize) -> Vec<(f64, f64)> {
    sweep
        .samples
        .iter()
        .map(|s| (s.wall_seconds, s.errors[m]))
        .collect()
}

/// The diagram: one panel per metric, one curve per family.
pub fn png(sweep: &Sweep, path: &Path) -> Result<(), String> {
    let mut families: Vec<&str> = Vec::new();
    for s in &sweep.samples {
        if !families.contains(&s.family.as_str()) {
            families.push(&s.family);
        }
    }
    let panels: Vec<WorkPrecisionPanel> = (0..sweep.metrics.len())
        .map(|m| {
            let pts = points(sweep, m);
            let series = families
                .iter()
                .map(|f| Series {
                    label: f.to_string(),
                    points: sweep
                        .samples
                        .iter()
                        .zip(&pts)
                        .filter(|(s, _)| s.family == *f)
                        .map(|(_, p)| *p)
                        .collect(),
                    style: SeriesStyle::LinePoints,
                })
                .collect();
            WorkPrecisionPanel {
                title: sweep.metrics[m].label.to_string(),
                x_label: "wall time [s]".into(),
                y_label: "error".into(),
                series,
                front: pareto_front(&pts).into_iter().map(|i| pts[i]).collect(),
                y_floor: 1e-6,
            }
        })
        .collect();
    crate::plot::work_precision_png(path, &panels, 2, &sweep.title)
        .map(|_| ())
        .map_err(|e| e.to_string())
}

/// Write `<name>.csv`, `<name>.png` and `<name>.txt` into `out`; returns the paths.
pub fn write(sweep: &Sweep, out: &Path) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    let stem = out.join(&sweep.name);
    let csv_path = stem.with_extension("csv");
    let txt_path = stem.with_extension("txt");
    let png_path = stem.with_extension("png");
    let w = |p: &Path, s: String| std::fs::write(p, s).map_err(|e| format!("{}: {e}", p.display()));
    w(&csv_path, csv(sweep))?;
    w(&txt_path, format!("{}\n\n{}", sweep.note, summary(sweep)))?;
    png(sweep, &png_path)?;
    Ok(vec![csv_path, png_path, txt_path])
}

/// `hotbed bench precision SCENE`: the Scene A sweep for a packed bed, else the Scene B sweep
/// (to `t_end`, default the scene's), written into `out`.
pub fn bench(
    scene: &str,
    out: &Path,
    t_end: Option<f64>,
    reduction: SceneAReduction,
) -> Result<(), String> {
    let s = crate::presets::load(scene).map_err(|e| e.to_string())?;
    let sweep = if is_packed_bed(&s) {
        let r = SceneAReduction {
            t_end: t_end.unwrap_or(reduction.t_end),
            ..reduction
        };
        scene_a_sweep(&s, &r, 5, true)?
    } else {
        scene_b_sweep(&s, t_end.unwrap_or(s.time.t_end), &[], &B_MACRO_STEPS, true)?
    };
    let text = summary(&sweep);
    print!("{text}");
    for p in write(&sweep, out)? {
        println!("wrote {}", p.display());
    }
    Ok(())
}
