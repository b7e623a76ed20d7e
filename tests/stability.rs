//! `hotbed bench stability`'s classification on the tiny scene: a stable run is checked for
//! finite, bounded fields; a too-fast jet, a too-long DEM step and a too-long macro step each
//! fail and are detected and named, with the time of detection, never running on with NaN;
//! a run whose energy balance drifts above the bound is classed as energy drift, with its time.

mod common;

use hotbed::bench::stability::{
    classify, energy_balance, energy_drift, run_case, Outcome, ENERGY_DRIFT_BOUND,
};
use hotbed::run::{Record, Row, RunError};

fn run(scheme: &str, jet: f64, substeps: usize, h: f64) -> (Outcome, Option<f64>, String) {
    let (s, r) = run_rec(scheme, jet, substeps, h);
    classify(&s, &r)
}

static RUN: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);

/// As the map runs it ([`run_case`]), on the tiny scene to 4.8 ms.
fn run_rec(
    scheme: &str,
    jet: f64,
    substeps: usize,
    h: f64,
) -> (hotbed::scene::Scene, Result<Record, RunError>) {
    // One folder per run: the tests of this file run in parallel threads of one process.
    let dir = std::env::temp_dir().join(format!(
        "hotbed-stab-{}-{}",
        std::process::id(),
        RUN.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    run_case(&common::tiny(), 4.8e-3, substeps, jet, h, scheme, &dir)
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

#[test]
fn energy_drift_is_detected_with_its_time() {
    // Gauss-Seidel gas first exchanges heat with the temperature the gas ends each step with:
    // the balance closes to round-off even at h = 64 dt_fluid.
    let (s, r) = run_rec("gauss_seidel_gas_first", 10.0, 10, 64.0 * 2.5e-5);
    let rec = r.as_ref().expect("runs");
    let b = energy_balance(&rec.columns, &rec.rows).expect("the balance columns are recorded");
    assert!(b.len() >= 2);
    let worst = b.iter().map(|d| d.relative).fold(0.0, f64::max);
    assert!(worst < 1e-6, "gas-first drift {worst:e}");
    let (c, _, msg) = classify(&s, &r);
    assert_eq!(c, Outcome::Stable, "{msg}");
    // Jacobi at h = 16 dt_fluid exchanges with a gas temperature 0.4 ms old while the jet
    // heats the bed: the first-order splitting error passes the bound, and the run is classed
    // by it with the time of the first macro step above it.
    let (s, r) = run_rec("jacobi", 10.0, 10, 16.0 * 2.5e-5);
    let rec = r.as_ref().expect("runs");
    let first = energy_drift(&rec.columns, &rec.rows, ENERGY_DRIFT_BOUND).expect("drifts");
    let (c, at, msg) = classify(&s, &r);
    assert_eq!(c, Outcome::EnergyDrift, "{msg}");
    assert_eq!(at, Some(first.t));
    assert!(first.relative > ENERGY_DRIFT_BOUND, "{first:?}");
    assert!(
        msg.contains("energy balance") && msg.contains("step"),
        "{msg}"
    );
    assert_eq!(Outcome::EnergyDrift.name(), "energy drift above bound");
}

#[test]
fn energy_drift_detector_on_a_synthetic_series() {
    let columns: Vec<String> = [
        "gas.gas_enthalpy",
        "dem.particle_enthalpy",
        "gas.boundary_enthalpy_in",
        "gas.boundary_heat_turnover",
    ]
    .map(String::from)
    .to_vec();
    // 10 J came in through the faces (turnover 10 J); the gas kept 4, the particles 6 - loss.
    let series = |loss: f64| -> Vec<Row> {
        (0..6)
            .map(|k| {
                let f = k as f64 / 5.0;
                Row {
                    t: 1e-3 * k as f64,
                    values: vec![2.0 + 4.0 * f, 600.0 + (6.0 - loss) * f, 10.0 * f, 10.0 * f],
                }
            })
            .collect()
    };
    // Conserved: no drift.
    assert!(energy_drift(&columns, &series(0.0), ENERGY_DRIFT_BOUND).is_none());
    // 0.3 J of 10 J lost (3 %, under the bound): still no drift.
    assert!(energy_drift(&columns, &series(0.3), ENERGY_DRIFT_BOUND).is_none());
    // 1 J of 10 J lost, spread over the run: the balance is taken from the first row with
    // t > 0 (row 1), so row 2 shows 0.2 J lost of 3 J moved (6.7 %): detected there.
    let d = energy_drift(&columns, &series(1.0), ENERGY_DRIFT_BOUND).expect("drift");
    assert_eq!(d.row, 2);
    assert!((d.t - 2e-3).abs() < 1e-15);
    assert!((d.error + 0.2).abs() < 1e-12, "{d:?}");
    // A NaN is a drift; a missing column means no balance.
    let mut nan = series(0.0);
    nan[4].values[0] = f64::NAN;
    assert_eq!(
        energy_drift(&columns, &nan, ENERGY_DRIFT_BOUND).map(|d| d.row),
        Some(4)
    );
    assert!(energy_balance(&columns[..3], &series(0.0)).is_none());
}
