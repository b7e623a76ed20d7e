//! Scene A of the precision bench: the packed bed cut down ([`SceneAReduction`]), compared with
//! the Schumann solution over the bed's cell layers, swept over cell size, convection scheme,
//! fluid step, macro step and kernel width.

use super::sweep::{print_sample, run_best_of, sample, Metric, Sample, Sweep};
use crate::analysis::schumann::PackedBed;
use crate::report;
use crate::run::Frame;
use crate::scene::{Bed, Convection, Scene};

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
