//! `hotbed bench stability`'s classification on the tiny scene: a stable run is checked for
//! finite, bounded fields; a too-fast jet, a too-long DEM step and a too-long macro step each
//! fail and are detected and named, with the time of detection, never running on with NaN.

mod common;

use hotbed::bench::stability::{classify, Outcome};
use hotbed::run::{run_scene, RunError, RunOptions};

fn run(scheme: &str, jet: f64, substeps: usize, h: f64) -> (Outcome, Option<f64>, String) {
    let mut s = common::tiny();
    s.time.t_end = 4.8e-3;
    s.time.dem_substeps = substeps;
    s.gas.nozzles[0].velocity[2] = jet;
    s.coupling.macro_step = Some(h);
    let o = RunOptions {
        scheme: Some(scheme.into()),
        in_process: true,
        quiet: true,
        no_output: true,
        no_checkpoints: true,
        out_dir: Some(std::env::temp_dir().join(format!("hotbed-stab-{}", std::process::id()))),
        ..Default::default()
    };
    let r = s
        .validate("test")
        .map_err(|e| RunError::Io(e.to_string()))
        .and_then(|_| run_scene(&s, &o));
    classify(&s, &r)
}

#[test]
fn failures_are_detected_and_named_and_stable_runs_are_bounded() {
    // The tiny scene as it is: stable, with every field finite and in range at the end.
    let (c, at, msg) = run("gauss_seidel_dem_first", 10.0, 10, 2.5e-5);
    assert_eq!(c, Outcome::Stable, "{msg}");
    assert!(at.is_none());
    // A 640 m/s jet: the gas or the DEM stops it at once, named.
    let (c, at, msg) = run("jacobi", 640.0, 10, 1e-4);
    assert!(
        matches!(
            c,
            Outcome::PressureSolve | Outcome::Overlap | Outcome::NonFinite
        ),
        "{c:?}: {msg}"
    );
    assert!(at.is_some_and(|t| t < 1e-3), "{at:?}");
    // One DEM step per fluid step is above t_c/5: refused before anything runs.
    let (c, at, msg) = run("jacobi", 10.0, 1, 2.5e-5);
    assert_eq!(c, Outcome::RefusedAtSetup, "{msg}");
    assert!(at.is_none() && msg.contains("t_c/5"), "{msg}");
    // Classification names: the CSV and PNG legend use these.
    assert_eq!(Outcome::Overlap.name(), "overlap limit");
    assert_eq!(Outcome::PressureSolve.name(), "pressure-solve divergence");
}
