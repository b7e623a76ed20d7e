//! `hotbed bench precision`: the Pareto front and the cheapest-within-bound choice on synthetic
//! data, and two properties of the measured errors that must hold whatever the timings are.
//! No wall-time asserts: only errors and the bookkeeping are checked.

use hotbed::bench::precision::{
    cheapest_within, pareto_front, reduce_scene_a, scene_a_errors, scene_b_sweep, schumann_bed,
    Metric, Sample, SceneAReduction, Sweep,
};
use hotbed::run::{run_scene, RunOptions};
use hotbed::scene::{Convection, Scene};
use std::path::PathBuf;

#[test]
fn pareto_front_of_a_synthetic_set() {
    let nan = f64::NAN;
    let pts = [
        (1.0, 5.0), // 0: cheapest: on the front
        (2.0, 3.0), // 1: on the front
        (3.0, 4.0), // 2: dominated by 1
        (4.0, 1.0), // 3: on the front
        (2.0, 3.0), // 4: equal to 1: only one of the two
        (0.5, nan), // 5: failed run: never on the front
        (5.0, 1.0), // 6: as accurate as 3 but dearer
        (2.0, 2.5), // 7: same cost as 1, more accurate: replaces 1
        (nan, 0.1), // 8: no time: never on the front
        (9.0, 0.0), // 9: exact: on the front
    ];
    assert_eq!(pareto_front(&pts), vec![0, 7, 3, 9]);
    assert!(pareto_front(&[]).is_empty());
    // Every point off the front is dominated by one on it.
    let front = pareto_front(&pts);
    for (i, p) in pts.iter().enumerate() {
        if front.contains(&i) || !(p.0.is_finite() && p.1.is_finite()) {
            continue;
        }
        assert!(
            front.iter().any(|&j| pts[j].0 <= p.0 && pts[j].1 <= p.1),
            "point {i} is neither on the front nor dominated"
        );
    }
}

#[test]
fn cheapest_within_a_bound() {
    let s = |label: &str, wall: f64, e: f64, failed: bool| Sample {
        family: "f".into(),
        label: label.into(),
        params: vec![],
        wall_seconds: wall,
        errors: vec![e],
        failure: failed.then(|| "boom".to_string()),
    };
    let sweep = Sweep {
        name: "t".into(),
        title: "t".into(),
        note: String::new(),
        metrics: vec![Metric {
            key: "e",
            label: "e",
        }],
        samples: vec![
            s("a", 1.0, 0.02, false),
            s("b", 3.0, 0.005, false),
            s("c", 2.0, 0.009, false),
            s("d", 0.1, 0.0, true),
            s("e", 9.0, 0.0005, false),
        ],
    };
    assert_eq!(cheapest_within(&sweep, 0, 0.01).unwrap().label, "c");
    assert_eq!(cheapest_within(&sweep, 0, 0.001).unwrap().label, "e");
    assert!(cheapest_within(&sweep, 0, 1e-4).is_none());
}

fn preset(name: &str) -> Scene {
    hotbed::presets::load(name).unwrap()
}

/// Scene A reduced to 24 layers to 0.6 s on 16 mm cells (4 spacings): the first-order
/// upwind convection is measurably worse than TVD against Schumann, and both are far from the
/// bound a broken run would give.
#[test]
fn scene_a_tvd_beats_first_order_upwind() {
    let r = SceneAReduction {
        cross: 5,
        layers: 24,
        t_end: 0.6,
    };
    let base = reduce_scene_a(&preset("scene_a"), &r).unwrap();
    // The analytic bed has the lattice's porosity, 1 - pi d^3 / (6 s^3).
    let (bed, [t0, t_in, z0, z1]) = schumann_bed(&base).unwrap();
    let (d, sp) = (3.95e-3, 4.0e-3);
    let exact = 1.0 - std::f64::consts::PI * d * d * d / (6.0 * sp * sp * sp);
    approx::assert_abs_diff_eq!(bed.eps, exact, epsilon = 1e-12);
    assert_eq!((t0, t_in, z0), (300.0, 301.0, 0.0));
    approx::assert_abs_diff_eq!(z1, 24.0 * sp, epsilon = 1e-12);
    let dir = tempfile::tempdir().unwrap();
    let mut rms = Vec::new();
    for conv in [Convection::Tvd, Convection::Upwind] {
        let mut s = base.clone();
        s.domain.cells[2] /= 4;
        s.particles.kernel_width = 1.0;
        s.gas.convection = conv;
        let opts = RunOptions {
            out_dir: Some(dir.path().to_path_buf()),
            in_process: true,
            quiet: true,
            no_output: true,
            no_checkpoints: true,
            ..Default::default()
        };
        let rec = run_scene(&s, &opts).unwrap();
        assert_eq!(rec.frames.len(), 3);
        let worst = rec
            .frames
            .iter()
            .map(|f| scene_a_errors(&s, f).unwrap()[0])
            .fold(0.0, f64::max);
        println!("{conv:?}: rms theta_p {worst:.4e}");
        rms.push(worst);
    }
    // Measured (16 mm cells): TVD 6.2 %, upwind 8.8 % rms. Upwind's numerical diffusion
    // u dz (1 - C) / 2 acts everywhere, TVD's only at the fronts and extrema: 1.2 x is a safe
    // margin that still fails if the option does nothing (equal errors).
    assert!(rms[1] > 1.2 * rms[0], "upwind {} vs TVD {}", rms[1], rms[0]);
    // Both resolve the front: far below the error of a bed that never heats (O(0.3)).
    assert!(rms[0] < 0.1 && rms[1] < 0.15, "{rms:?}");
}

/// On the tiny scene, Gauss-Seidel (DEM first) is first-order in the macro step: its error
/// against the tight iterative reference at h = 8 dt_fluid is larger than at h = dt_fluid.
#[test]
fn gauss_seidel_error_grows_with_the_macro_step() {
    let s =
        Scene::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tiny.toml"))
            .unwrap();
    let sweep = scene_b_sweep(&s, 0.005, &["gauss_seidel_dem_first"], &[1, 8], false).unwrap();
    assert_eq!(sweep.samples.len(), 2);
    for smp in &sweep.samples {
        assert!(smp.failure.is_none(), "{}: {:?}", smp.label, smp.failure);
        println!("{}: {:?}", smp.label, smp.errors);
    }
    let (e1, e8) = (&sweep.samples[0].errors, &sweep.samples[1].errors);
    // Solids fraction and gas temperature (the tiny bed makes no bubble: those two are NaN).
    for m in 0..2 {
        assert!(e1[m].is_finite() && e8[m].is_finite());
        // A first-order coupling error grows ~8x from h = dt to 8 dt (measured: 3.0e-4 -> 9.0e-2
        // for 1 - eps, 1.2e-2 -> 0.24 for T_gas: the bed's response amplifies it); demand 2x,
        // which leaves room for the reference's own tolerance and still fails if h had no effect.
        assert!(
            e8[m] > 2.0 * e1[m],
            "{}: h=8dt {} vs h=dt {}",
            sweep.metrics[m].key,
            e8[m],
            e1[m]
        );
    }
    assert!(
        e1[2].is_nan() && e1[3].is_nan(),
        "no bubble in the tiny bed: {e1:?}"
    );
}
