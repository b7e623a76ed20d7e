//! Scene B of the precision bench: a bubbling bed against a reference run of the same scene
//! (iterative IQN-ILS at h = dt_fluid), every coupling scheme and relaxation at several macro
//! steps, by the solids fraction, the gas temperature and the bubble.

use super::sweep::{print_sample, run, sample, Metric, Sweep};
use crate::report;
use crate::run::Frame;
use crate::scene::{Bed, Scene};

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
