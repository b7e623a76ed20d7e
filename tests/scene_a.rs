//! Scene A reduced (seed Section 4): the packed bed of fixed copper spheres heated by hot water,
//! end to end through both FMUs, against the Schumann (1929) analytic solution and a fine 1-D
//! solve of the same model.

use hotbed::run::{run_scene, RunOptions};
use hotbed::scene::Scene;
use std::path::PathBuf;

#[test]
fn packed_bed_matches_schumann() {
    let scene = Scene::load(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/scene_a_small.toml"),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let opts = RunOptions {
        out_dir: Some(dir.path().to_path_buf()),
        quiet: true,
        no_output: true,
        ..Default::default()
    };
    let rec = run_scene(&scene, &opts).expect("scene A through both FMUs");
    let summary = hotbed::report::summary(&scene, &rec);
    let pb = &summary["packed_bed"];
    println!("{}", serde_json::to_string_pretty(pb).unwrap());
    // The mapped porosity of a primitive cubic array, 1 - pi d^3 / (6 s^3) = 0.49579 for
    // d = 3.95 mm, s = 4.0 mm (the seed prints 0.4935). Particles sit at cell centres, so the
    // kernel puts each one wholly in its cell: exact to round-off.
    let (d, s) = (3.95e-3, 4.0e-3);
    let exact = 1.0 - std::f64::consts::PI * d * d * d / (6.0 * s * s * s);
    let eps = pb["bed_porosity_mapped"].as_f64().unwrap();
    approx::assert_abs_diff_eq!(eps, exact, epsilon = 1e-9);
    for e in pb["errors_vs_schumann"].as_array().unwrap() {
        let t = e["t"].as_f64().unwrap();
        let rms = e["rms_error_theta_p"].as_f64().unwrap();
        let max = e["max_abs_error_theta_p"].as_f64().unwrap();
        let fine = e["fine_1d_rms_error"].as_f64().unwrap();
        println!("t = {t}: rms {rms:.4}, max {max:.4}, fine 1-D rms {fine:.5}");
        // The fine 1-D solve (4000 cells, characteristics) is second order: near exact.
        assert!(fine < 5e-3, "fine 1-D solve at t = {t}: rms {fine}");
        // The same model solved finely (above) is within 2e-4 of Schumann, so what remains is
        // hotbed's own discretisation: first-order splitting of the interphase exchange, whose
        // size per step is h a dt / ((1-eps) rho_p Cp_p) = 0.009, and TVD convection at a
        // Courant number u dt / dz = 0.1 on 4 mm cells. Both are errors of about 1 % of the
        // temperature step; rms < 0.03 and max < 0.1 allow three times that (the front is
        // steepest at early times, where the largest pointwise error sits).
        assert!(rms < 0.03, "hotbed at t = {t}: rms {rms}");
        assert!(max < 0.1, "hotbed at t = {t}: max {max}");
    }
    // The front (theta_p = 1/2) sits where Schumann puts it, within one cell (4 mm).
    let bed_len = 0.2;
    for f in &rec.frames {
        let theta: Vec<f64> = f.t_solid.iter().map(|t| t - 300.0).collect();
        let k = theta
            .iter()
            .position(|th| *th < 0.5)
            .expect("a front inside the bed");
        assert!(k > 0, "front at the inlet at t = {}", f.t);
        let z_sim = 0.004 * (k as f64 - 0.5 + (theta[k - 1] - 0.5) / (theta[k - 1] - theta[k]));
        let bed = hotbed::analysis::schumann::PackedBed {
            eps,
            u: 0.1,
            reading: hotbed::analysis::schumann::VelocityReading::Superficial,
            d,
            rho: 1000.0,
            cp: 4187.0,
            rho_p: 8400.0,
            cp_p: 385.0,
            h: pb["h_gunn_W_m2K"].as_f64().unwrap(),
        };
        let z_ana = bisect(|z| bed.solid_theta(z, f.t) - 0.5, 0.0, bed_len);
        println!("t = {}: front at {z_sim:.4} m, Schumann {z_ana:.4} m", f.t);
        assert!((z_sim - z_ana).abs() < 0.004, "front at t = {}", f.t);
    }
}

fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    for _ in 0..100 {
        let m = 0.5 * (a + b);
        if (f(a) > 0.0) == (f(m) > 0.0) {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}
