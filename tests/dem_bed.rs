//! A settled bed: wall forces carry the bed's weight, the porosity mapping conserves solid volume,
//! the bulk porosity is that of a random packing; bed files round-trip.

use hotbed::dem::bed::{build_bed, load_bed, save_bed};
use hotbed::dem::DemSolver;
use hotbed::scene::Scene;
use std::f64::consts::PI;

fn scene() -> Scene {
    let text = r#"
name = "settle_test"
[time]
t_end = 0.1
dt_fluid = 2.5e-5
dem_substeps = 10
[domain]
lx = 0.024
ly = 0.024
lz = 0.04
cells = [3, 3, 5]
[gas]
model = "ideal_gas"
viscosity = 1.8e-5
conductivity = 0.026
cp = 1010
temperature = 300
[gas.boundaries]
x_min = { kind = "no_slip" }
x_max = { kind = "no_slip" }
y_min = { kind = "no_slip" }
y_max = { kind = "no_slip" }
z_min = { kind = "no_slip" }
z_max = { kind = "no_slip" }
[particles]
diameter = "2 mm"
density = 2526
cp = 840
temperature = 300
e_n = 0.97
beta_0 = 0.33
friction = 0.1
k_n = 10000
[particles.bed]
kind = "fill"
height = "1.6 cm"
settle_time = "0.15 s"
"#;
    Scene::from_toml(text, "settle_test").unwrap()
}

/// Settle ~1300 spheres (2 mm glass, the seed's stiffness), then run 2000 more steps.
/// * Momentum balance: with the Euler scheme P^{n+1} - P^n = dt F^n exactly, so the time-averaged
///   force of the bed on all walls equals the weight minus dP/dt to round-off (1e-9 W).
/// * The bottom wall alone carries the weight up to the side-wall friction (Janssen; <= mu = 10 %)
///   and the residual motion: within 10 %.
/// * Solid volume of the porosity field = sum V_a to 1e-12.
/// * Bulk porosity (away from walls and the free surface, by point sampling 40^3 points, sampling
///   error ~ 0.5 %) within 0.35-0.45.
#[test]
fn settled_bed_weight_porosity_and_file() {
    let sc = scene();
    let p = build_bed(&sc, None).unwrap();
    let n = p.len();
    let mut s = DemSolver::new(&sc, p).unwrap();
    let weight: f64 = s.particles.mass.iter().sum::<f64>() * 9.81;
    let steps = 2000;
    let p0: f64 = (0..n)
        .map(|i| s.particles.mass[i] * s.particles.v[i][2])
        .sum();
    let mut wall_z = 0.0;
    let mut bottom = 0.0;
    for _ in 0..steps {
        s.step().unwrap();
        let f = s.wall_forces();
        wall_z += f.iter().map(|w| w[2]).sum::<f64>();
        bottom += f[4][2];
    }
    let dt = s.params.dt;
    let t = steps as f64 * dt;
    let p1: f64 = (0..n)
        .map(|i| s.particles.mass[i] * s.particles.v[i][2])
        .sum();
    let walls = wall_z / steps as f64;
    let bottom = bottom / steps as f64;
    // Force on walls (downward = negative z) balances weight minus the bed's momentum change.
    let expect = -weight - (p1 - p0) / t;
    println!(
        "{n} particles: weight {weight:.6e} N, walls {walls:.6e} N, bottom {bottom:.6e} N \
         (ratio {:.4}), dP/dt {:.3e} N, KE {:.3e} J",
        -bottom / weight,
        (p1 - p0) / t,
        s.kinetic_energy()
    );
    assert!((walls - expect).abs() < 1e-9 * weight);
    assert!((-bottom / weight - 1.0).abs() < 0.10);

    let eps = s.porosity();
    let vc = sc.domain.grid().cell_volume();
    let solid: f64 = (0..n).map(|i| s.particles.volume(i)).sum();
    let mapped: f64 = eps.iter().map(|e| (1.0 - e) * vc).sum();
    assert!((mapped - solid).abs() < 1e-12 * solid);

    // Bulk porosity in [2d, L-2d] x [2d, L-2d] x [2d, top - 3d].
    let d = 0.002;
    let top = s.particles.x.iter().map(|x| x[2]).fold(0.0, f64::max);
    let lo = [2.0 * d, 2.0 * d, 2.0 * d];
    let hi = [0.024 - 2.0 * d, 0.024 - 2.0 * d, top - 3.0 * d];
    let m = 40;
    let mut inside = 0usize;
    for a in 0..m {
        for b in 0..m {
            for c in 0..m {
                let q = [
                    lo[0] + (a as f64 + 0.5) / m as f64 * (hi[0] - lo[0]),
                    lo[1] + (b as f64 + 0.5) / m as f64 * (hi[1] - lo[1]),
                    lo[2] + (c as f64 + 0.5) / m as f64 * (hi[2] - lo[2]),
                ];
                if s.particles
                    .x
                    .iter()
                    .any(|x| (0..3).map(|k| (x[k] - q[k]).powi(2)).sum::<f64>() < 0.25 * d * d)
                {
                    inside += 1;
                }
            }
        }
    }
    let bulk = 1.0 - inside as f64 / (m * m * m) as f64;
    println!(
        "bulk porosity {bulk:.4} (top {top:.4} m, solid {:.3e} m3 = {:.0} x {:.3e})",
        solid,
        n,
        PI / 6.0 * d.powi(3)
    );
    assert!((0.35..=0.45).contains(&bulk), "bulk porosity {bulk}");

    // Bed file round trip (bit-exact) and errors naming the file.
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("bed.dat");
    save_bed(&f, &s.particles).unwrap();
    let q = load_bed(&f).unwrap();
    let idx = s.index_of_id();
    for (k, &i) in idx.iter().enumerate() {
        assert_eq!(q.x[k], s.particles.x[i]);
        assert_eq!(q.v[k], s.particles.v[i]);
    }
    std::fs::write(&f, "not a bed\n").unwrap();
    let e = load_bed(&f).unwrap_err().to_string();
    assert!(e.contains("bed.dat") && e.contains("header"), "{e}");
}
