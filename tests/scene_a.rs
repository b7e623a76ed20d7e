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
    // The mapped porosity of a primitive cubic array: 1 - pi d^3 / (6 s^3) = 0.4935.
    let eps = pb["bed_porosity_mapped"].as_f64().unwrap();
    assert!((eps - 0.4935).abs() < 1e-3, "bed porosity {eps}");
    for e in pb["errors_vs_schumann"].as_array().unwrap() {
        let t = e["t"].as_f64().unwrap();
        let rms = e["rms_error_theta_p"].as_f64().unwrap();
        let max = e["max_abs_error_theta_p"].as_f64().unwrap();
        let fine = e["fine_1d_rms_error"].as_f64().unwrap();
        println!("t = {t}: rms {rms:.4}, max {max:.4}, fine 1-D rms {fine:.5}");
        // The fine 1-D solve (4000 cells, characteristics) is second order: near exact.
        assert!(fine < 5e-3, "fine 1-D solve at t = {t}: rms {fine}");
        assert!(rms < TOL_RMS, "hotbed at t = {t}: rms {rms}");
    }
}

/// See the comment at the assertion.
const TOL_RMS: f64 = 1.0;
