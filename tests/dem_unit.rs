//! The DEM FMI unit in-process through the `Unit` trait: start values, bad inputs refused with the
//! field and cell, time-step checks, state save/restore, bed.dat resources, determinism.

use fmi2_shell::{Log, Unit};
use hotbed::dem::{save_bed, DemUnit};
use std::path::Path;

fn scene_text(dt_fluid: f64) -> String {
    format!(
        r#"
name = "unit_test"
[time]
t_end = 0.1
dt_fluid = {dt_fluid}
dem_substeps = 10
[domain]
lx = 0.036
ly = 0.036
lz = 0.03
cells = [4, 4, 3]
[gas]
model = "ideal_gas"
viscosity = 1.8e-5
conductivity = 0.026
cp = 1010
temperature = 300
initial_velocity = [0.0, 0.0, 0.3]
[gas.boundaries]
x_min = {{ kind = "no_slip" }}
x_max = {{ kind = "no_slip" }}
y_min = {{ kind = "no_slip" }}
y_max = {{ kind = "no_slip" }}
z_min = {{ kind = "no_slip" }}
z_max = {{ kind = "no_slip" }}
[particles]
diameter = "2 mm"
density = 2526
cp = 840
temperature = 350
e_n = 0.97
beta_0 = 0.33
friction = 0.1
k_n = 10000
[particles.bed]
kind = "cubic_lattice"
count = [16, 16, 5]
spacing = "2.2 mm"
origin = [0.0005, 0.0005, 0.0001]
"#
    )
}

fn unit_in(dir: &Path, dt_fluid: f64) -> Result<DemUnit, String> {
    std::fs::write(dir.join("scene.toml"), scene_text(dt_fluid)).unwrap();
    DemUnit::instantiate(Some(dir), &Log::silent())
}

fn ready(dir: &Path) -> DemUnit {
    let mut u = unit_in(dir, 2.5e-5).unwrap();
    u.enter_initialization(&Log::silent()).unwrap();
    u.exit_initialization(&Log::silent()).unwrap();
    u
}

fn var(u: &DemUnit, name: &str) -> usize {
    u.variables()
        .vars
        .iter()
        .position(|v| v.name == name)
        .unwrap_or_else(|| panic!("no variable {name}"))
}

fn block(u: &DemUnit, name: &str) -> Vec<f64> {
    let mut out = vec![0.0; 48];
    u.get_real(var(u, name), 0, &mut out).unwrap();
    out
}

fn scalar(u: &DemUnit, name: &str) -> f64 {
    let mut out = [0.0];
    u.get_real(var(u, name), 0, &mut out).unwrap();
    out[0]
}

#[test]
fn outputs_after_initialization_and_bad_inputs() {
    let dir = tempfile::tempdir().unwrap();
    let mut u = ready(dir.path());
    let log = Log::silent();
    let mut n = [0i32];
    u.get_integer(var(&u, "n_particles"), 0, &mut n).unwrap();
    assert_eq!(n[0], 16 * 16 * 5);
    assert_eq!(scalar(&u, "mean_particle_temperature"), 350.0);
    // Solid volume of the porosity field = the particles' volume.
    let eps = block(&u, "porosity");
    let vc = 0.009 * 0.009 * 0.01;
    let solid: f64 = eps.iter().map(|e| (1.0 - e) * vc).sum();
    let v_p = 1280.0 * std::f64::consts::PI / 6.0 * 0.002f64.powi(3);
    assert!((solid - v_p).abs() < 1e-12 * v_p);
    // Gas at 0.3 m/s up through the bed (1.1 cm high): beta and heat_coeff are positive in the
    // bottom layer of cells, zero in the empty top layer (z > 2 cm).
    for name in ["beta", "heat_coeff"] {
        let b = block(&u, name);
        assert!(b[..16].iter().all(|b| *b > 0.0), "{name} {b:?}");
        assert!(b[32..].iter().all(|b| *b == 0.0), "{name} {b:?}");
    }

    let t0 = u.time();
    let before = bincode::serialize(&u.save_state()).unwrap();
    // NaN in T_gas, cell 17.
    let t_var = var(&u, "T_gas");
    u.set_real(t_var, 17, &[f64::NAN]).unwrap();
    let e = u.do_step(t0, 2.5e-5, &log).unwrap_err();
    assert!(e.contains("T_gas") && e.contains("17"), "{e}");
    u.set_real(t_var, 17, &[300.0]).unwrap();
    // Negative density, cell 5.
    let r_var = var(&u, "rho_gas");
    u.set_real(r_var, 5, &[-1.0]).unwrap();
    let e = u.do_step(t0, 2.5e-5, &log).unwrap_err();
    assert!(e.contains("rho_gas") && e.contains("[5]"), "{e}");
    u.set_real(r_var, 5, &[1.17]).unwrap();
    // A step that is not a whole number of DEM steps.
    let e = u.do_step(t0, 2.5e-5 * 1.37, &log).unwrap_err();
    assert!(e.contains("whole multiple"), "{e}");
    assert_eq!(u.time(), t0);
    let mut after = u.save_state();
    after.inputs = bincode::deserialize::<hotbed::dem::unit::DemCore>(&before)
        .unwrap()
        .inputs;
    assert_eq!(
        bincode::serialize(&after).unwrap(),
        before,
        "a refused step changed the state"
    );
    // Fixed parameters cannot change after initialization.
    assert!(u.set_real(var(&u, "k_n"), 0, &[5e3]).is_err());
}

#[test]
fn time_step_limit_refused() {
    let dir = tempfile::tempdir().unwrap();
    // dt_dem = 2.5e-5 s > t_c/5 = 1.4e-5 s for 2 mm glass at k_n = 1e4 N/m.
    let e = unit_in(dir.path(), 2.5e-4).err().unwrap();
    assert!(e.contains("t_c/5") && e.contains("2.5e-5"), "{e}");
}

/// Run 20 macro steps of the falling lattice (1280 particles: two force chunks) on a pool
/// of `threads` threads; returns the serialized final state.
fn run(threads: usize, dir: &Path) -> Vec<u8> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut u = ready(dir);
        let log = Log::silent();
        for k in 0..20 {
            u.do_step(k as f64 * 2.5e-4, 2.5e-4, &log).unwrap();
        }
        bincode::serialize(&u.save_state()).unwrap()
    })
}

#[test]
fn deterministic_and_restorable() {
    let dir = tempfile::tempdir().unwrap();
    let a = run(1, dir.path());
    let b = run(1, dir.path());
    assert_eq!(a, b, "1 thread: two runs differ");
    let c = run(2, dir.path());
    let d = run(2, dir.path());
    assert_eq!(c, d, "2 threads: two runs differ");
    // The design makes the result independent of the thread count too.
    assert_eq!(a, c, "1 vs 2 threads differ");

    // Save, step, restore, step again: bit-identical.
    let log = Log::silent();
    let mut u = ready(dir.path());
    u.do_step(0.0, 2.5e-4, &log).unwrap();
    let s = u.save_state();
    u.do_step(2.5e-4, 5e-4, &log).unwrap();
    let first = bincode::serialize(&u.save_state()).unwrap();
    let ke = scalar(&u, "kinetic_energy");
    assert!(ke > 0.0);
    u.restore_state(&s).unwrap();
    u.do_step(2.5e-4, 5e-4, &log).unwrap();
    assert_eq!(bincode::serialize(&u.save_state()).unwrap(), first);
    // Reset: back to the instantiated state.
    u.reset(&log).unwrap();
    assert_eq!(u.time(), 0.0);
}

#[test]
fn bed_resource_and_snapshots() {
    let dir = tempfile::tempdir().unwrap();
    let log = Log::silent();
    // Ship a bed of 10 particles as resources/bed.dat: the unit must load it.
    let mut p = hotbed::dem::Particles::default();
    for k in 0..10 {
        p.push(
            [0.003 + 0.003 * k as f64, 0.01, 0.002],
            0.002,
            2526.0,
            320.0,
            false,
        );
    }
    save_bed(&dir.path().join(hotbed::dem::BED_RESOURCE), &p).unwrap();
    let mut u = unit_in(dir.path(), 2.5e-5).unwrap();
    let out = dir.path().join("vtk");
    u.set_string(var(&u, "output_dir"), out.to_str().unwrap())
        .unwrap();
    u.set_real(var(&u, "vtk_interval"), 0, &[1e-4]).unwrap();
    u.exit_initialization(&log).unwrap();
    let mut n = [0i32];
    u.get_integer(var(&u, "n_particles"), 0, &mut n).unwrap();
    assert_eq!(n[0], 10);
    for k in 0..8 {
        u.do_step(k as f64 * 2.5e-5, 2.5e-5, &log).unwrap();
    }
    // Snapshots at t = 0, 1e-4, 2e-4.
    let files = std::fs::read_dir(&out).unwrap().count();
    assert_eq!(files, 3);
    let text = std::fs::read_to_string(out.join("dem_00000.vtk")).unwrap();
    assert!(text.contains("POINTS 10 double") && text.contains("temperature"));
}

/// Each fixed parameter is checked against its own declared range at initialisation, and the
/// refusal names it: e_n and beta_0 in (0, 1], friction in [0, inf), the rest positive.
#[test]
fn parameters_are_checked_against_their_ranges_by_name() {
    let dir = tempfile::tempdir().unwrap();
    for (name, bad, good) in [
        ("e_n", 1.2, 0.9),
        ("beta_0", 0.0, 0.33),
        ("friction", -0.1, 0.0),
        ("k_t", f64::NAN, 3000.0),
        ("gas_viscosity", -1.8e-5, 1.8e-5),
        ("particle_cp", 0.0, 840.0),
    ] {
        for (v, ok) in [(bad, false), (good, true)] {
            let mut u = unit_in(dir.path(), 2.5e-5).unwrap();
            u.enter_initialization(&Log::silent()).unwrap();
            u.set_real(var(&u, name), 0, &[v]).unwrap();
            let r = u.exit_initialization(&Log::silent());
            match (r, ok) {
                (Ok(()), true) => {}
                (Err(e), false) => assert!(e.contains(name) && e.contains("range"), "{e}"),
                (r, _) => panic!("{name} = {v}: {r:?}"),
            }
        }
    }
}
