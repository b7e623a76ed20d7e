//! The exactness claims of `hotbed bench skips`: the exact skips give the full model's results
//! to round-off, and a scene of fixed particles computes no contacts and moves nothing. (No
//! wall time is asserted; the bench measures it.)

mod common;

use hotbed::bench::skips::{contact_substeps, coupled, isothermal, reduced_scene_a};
use hotbed::dem::{DemSolver, GasFields};
use std::sync::Mutex;

/// The bench switches are process-wide: tests that run the DEM take turns.
static SERIAL: Mutex<()> = Mutex::new(());

fn field<'a>(f: &'a [(String, Vec<f64>)], name: &str) -> &'a [f64] {
    &f.iter().find(|(n, _)| n == name).expect(name).1
}

/// Largest |a - b| over the cells where both are finite; NaN at the same cells in both.
fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            assert_eq!(x.is_nan(), y.is_nan());
            if x.is_nan() {
                0.0
            } else {
                (x - y).abs()
            }
        })
        .fold(0.0, f64::max)
}

#[test]
fn energy_off_in_an_isothermal_scene_gives_the_same_fields() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let on = isothermal(&common::tiny());
    assert!(on.gas.energy);
    let mut off = on.clone();
    off.gas.energy = false;
    let (_, a) = coupled(&on, "test-energy-on").unwrap();
    let (_, b) = coupled(&off, "test-energy-off").unwrap();
    for (name, scale) in [
        ("porosity", 1.0),
        ("u_x", 1.0),
        ("u_z", 1.0),
        ("T_gas", 300.0),
    ] {
        let d = max_diff(field(&a, name), field(&b, name));
        assert!(
            d <= 1e-12 * scale,
            "{name}: energy on and off differ by {d:e}"
        );
    }
    // The energy equation keeps a uniform temperature uniform: T_gas stays at 300 K.
    assert!(field(&a, "T_gas").iter().all(|t| (t - 300.0).abs() < 1e-9));
}

#[test]
fn fixed_particles_compute_no_contacts_and_do_not_move() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let scene = reduced_scene_a().unwrap();
    assert!(scene.particles.fixed);
    let bed = hotbed::dem::bed::build_bed(&scene, None).unwrap();
    let mut dem = DemSolver::new(&scene, bed).unwrap();
    let x0 = dem.particles.x.clone();
    let builds = dem.list.builds;
    let cells = scene.domain.grid().cells();
    let g = &scene.gas;
    let gas = GasFields::uniform(
        cells,
        [0.0, 0.0, 0.2],
        g.pressure,
        301.0,
        1000.0,
        g.viscosity,
        g.conductivity,
        g.cp,
    );
    let h = scene.macro_step();
    for _ in 0..5 {
        let _ = dem.coupling_fields(&gas, h);
        dem.advance(h, Some(&gas)).unwrap();
    }
    // No pair and no wall in the neighbour list: no contact can be computed, and none was.
    assert!(dem.list.j.is_empty(), "{} entries", dem.list.j.len());
    assert_eq!(dem.list.builds, builds, "no rebuild");
    assert_eq!(dem.max_overlap_ratio, 0.0);
    assert_eq!(dem.particles.x, x0, "fixed particles moved");
    assert!(dem.particles.v.iter().all(|v| *v == [0.0; 3]));
    // The heat exchange still runs: the particles warm towards the 301 K liquid.
    assert!(dem.particles.temperature.iter().all(|t| *t > 300.0));
}

#[test]
fn the_fixed_particle_skip_equals_the_full_path() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let mut skip = reduced_scene_a().unwrap();
    skip.time.t_end = 5.0 * skip.time.dt_fluid;
    let mut full = skip.clone();
    full.time.dem_substeps = contact_substeps(&skip);
    assert!(full.time.dem_substeps >= 10);
    full.particles.skips.fixed_particles = false;
    let a = coupled(&full, "test-fixed-full");
    let (_, a) = a.unwrap();
    let (_, b) = coupled(&skip, "test-fixed-skip").unwrap();
    for name in ["porosity", "T_gas", "T_solid", "u_z"] {
        let d = max_diff(field(&a, name), field(&b, name));
        assert_eq!(
            d, 0.0,
            "{name}: the fixed-particle skip changes the result by {d:e}"
        );
    }
}

#[test]
fn neighbour_rebuilds_at_half_skin_match_rebuilding_every_step() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let s = common::tiny();
    let mut every = s.clone();
    every.particles.skips.half_skin_rebuild = false;
    let a = coupled(&every, "test-rebuild-every");
    let (_, a) = a.unwrap();
    let (_, b) = coupled(&s, "test-rebuild-half-skin").unwrap();
    // The same contacts; only the order of the force sums differs (the re-sort), so the
    // fields agree to round-off grown over the run.
    for (name, tol) in [("porosity", 1e-9), ("u_z", 1e-7), ("T_gas", 1e-6)] {
        let d = max_diff(field(&a, name), field(&b, name));
        assert!(d <= tol, "{name}: {d:e}");
    }
}
