//! The deposition packing (`packing = "deposition"`, `dem::deposit`): no sphere overlaps
//! another or a wall, every sphere rests (gravity lies in the cone of its contact normals, as
//! a frictionless sphere at rest needs), and the bulk solid fraction is that of
//! sequential deposition (Visscher & Bolsterli 1972: 0.582).

use hotbed::dem::deposit::deposit;
use hotbed::dem::Particles;
use hotbed::scene::Scene;
use std::f64::consts::PI;

fn scene(sizes: &str, bed: &str) -> Scene {
    let text = format!(
        r#"
name = "deposit_test"
[time]
t_end = 0.1
dt_fluid = 2.5e-5
dem_substeps = 10
[domain]
lx = 0.02
ly = 0.02
lz = 0.05
cells = [2, 2, 5]
[gas]
model = "ideal_gas"
viscosity = 1.8e-5
conductivity = 0.026
cp = 1010
temperature = 300
[gas.boundaries]
x_min = {{ kind = "no_slip" }}
x_max = {{ kind = "no_slip" }}
y_min = {{ kind = "no_slip" }}
y_max = {{ kind = "no_slip" }}
z_min = {{ kind = "no_slip" }}
z_max = {{ kind = "no_slip" }}
[particles]
diameter = "1 mm"
{sizes}
density = 2526
cp = 840
temperature = 300
e_n = 0.97
beta_0 = 0.33
friction = 0.1
k_n = 7000
[particles.bed]
{bed}
"#
    );
    Scene::from_toml(&text, "deposit_test").unwrap()
}

/// Whether `up` lies in the cone of `normals` (some <= 3 of them carry it with forces >= 0:
/// Caratheodory), to `tol`.
fn carried(normals: &[[f64; 3]], tol: f64) -> bool {
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let up = [0.0, 0.0, 1.0];
    let m = normals.len();
    for a in 0..m {
        // One: along up.
        if dot(normals[a], up) > 1.0 - tol {
            return true;
        }
        for b in a + 1..m {
            // Two: up in their plane, both forces >= 0.
            let (na, nb) = (normals[a], normals[b]);
            let c = dot(na, nb);
            let den = 1.0 - c * c;
            if den > 1e-12 {
                let fa = (na[2] - c * nb[2]) / den;
                let fb = (nb[2] - c * na[2]) / den;
                let res: [f64; 3] = std::array::from_fn(|k| fa * na[k] + fb * nb[k] - up[k]);
                if fa >= -tol && fb >= -tol && dot(res, res).sqrt() < tol {
                    return true;
                }
            }
            for &nc in &normals[b + 1..] {
                let det = dot(na, cross(nb, nc));
                if det.abs() < 1e-9 {
                    continue;
                }
                let f = [
                    dot(up, cross(nb, nc)) / det,
                    dot(na, cross(up, nc)) / det,
                    dot(na, cross(nb, up)) / det,
                ];
                if f.iter().all(|&x| x >= -tol) {
                    return true;
                }
            }
        }
    }
    false
}

/// Overlaps, walls and rest of every sphere; returns the worst overlap / d.
fn check_packing(sc: &Scene, p: &Particles) -> f64 {
    let size = [sc.domain.lx, sc.domain.ly, sc.domain.lz];
    let n = p.len();
    let mut worst: f64 = 0.0;
    let mut normals: Vec<Vec<[f64; 3]>> = vec![Vec::new(); n];
    for i in 0..n {
        let ri = 0.5 * p.diameter[i];
        #[allow(clippy::needless_range_loop)]
        for a in 0..3 {
            assert!(
                p.x[i][a] >= ri * (1.0 - 1e-9) && p.x[i][a] <= size[a] - ri * (1.0 - 1e-9),
                "sphere {i} outside the box along axis {a}: {:?}",
                p.x[i]
            );
        }
        // Floor and side walls touching: their normals.
        let touch = 1e-9 * ri;
        if p.x[i][2] - ri < touch {
            normals[i].push([0.0, 0.0, 1.0]);
        }
        for (a, sgn) in [(0, 1.0), (1, 1.0)] {
            if p.x[i][a] - ri < touch {
                let mut nv = [0.0; 3];
                nv[a] = sgn;
                normals[i].push(nv);
            }
            if size[a] - p.x[i][a] - ri < touch {
                let mut nv = [0.0; 3];
                nv[a] = -sgn;
                normals[i].push(nv);
            }
        }
        for j in i + 1..n {
            let d: [f64; 3] = std::array::from_fn(|k| p.x[i][k] - p.x[j][k]);
            let dist = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let s = 0.5 * (p.diameter[i] + p.diameter[j]);
            worst = worst.max((s - dist) / (2.0 * ri.min(0.5 * p.diameter[j])));
            if dist < s * (1.0 + 1e-9) {
                let u: [f64; 3] = std::array::from_fn(|k| d[k] / dist);
                normals[i].push(u);
                normals[j].push([-u[0], -u[1], -u[2]]);
            }
        }
    }
    let unsupported: Vec<usize> = (0..n).filter(|&i| !carried(&normals[i], 1e-6)).collect();
    assert!(
        unsupported.is_empty(),
        "{} of {n} spheres not at rest on their contacts, e.g. {:?}",
        unsupported.len(),
        &unsupported[..unsupported.len().min(5)],
    );
    worst
}

/// 6,400 spheres of 1 mm in a 20 x 20 d box: no overlap beyond round-off (1e-9 d), every sphere
/// at rest; the solid fraction 3 d away from the walls and the floor and 4 d under the top, by
/// point sampling (20^3 points, binomial sampling error 0.0055), within 0.565-0.60 of the 0.582
/// that Visscher & Bolsterli give for an unbounded deposit (three sampling errors, the sample's
/// ends keeping some wall order).
#[test]
fn deposition_rests_without_overlap_at_the_random_loose_fraction() {
    let sc = scene(
        "",
        r#"kind = "fill"
height = "1.4 cm"
packing = "deposition""#,
    );
    let n = (0.6 * 0.02 * 0.02 * 0.014 / (PI / 6.0 * 1e-9)).round() as usize;
    let t = std::time::Instant::now();
    let p = deposit(&sc, n, 1).unwrap();
    eprintln!(
        "deposited {n} spheres in {:.2} s",
        t.elapsed().as_secs_f64()
    );
    assert_eq!(p.len(), n);
    let worst = check_packing(&sc, &p);
    assert!(worst < 1e-9, "worst overlap {worst:e} d");
    let top = p.x.iter().map(|x| x[2]).fold(0.0f64, f64::max);
    let (lo, hi) = ([3e-3, 3e-3, 3e-3], [0.017, 0.017, top - 4e-3]);
    assert!(hi[2] > lo[2] + 5e-3, "bed too shallow: top {top}");
    let m = 20;
    let mut inside = 0usize;
    for a in 0..m {
        for b in 0..m {
            for c in 0..m {
                let q: [f64; 3] = std::array::from_fn(|k| {
                    let f = ([a, b, c][k] as f64 + 0.5) / m as f64;
                    lo[k] + f * (hi[k] - lo[k])
                });
                if p.x.iter().any(|x| {
                    let d2: f64 = (0..3).map(|k| (x[k] - q[k]).powi(2)).sum();
                    d2 < 0.25e-6
                }) {
                    inside += 1;
                }
            }
        }
    }
    let phi = inside as f64 / (m * m * m) as f64;
    eprintln!("bulk solid fraction {phi:.4}");
    assert!((0.565..=0.60).contains(&phi), "bulk solid fraction {phi}");
}

/// Two sizes (1 and 1.6 mm, half each by number): no overlap, every sphere at rest.
#[test]
fn deposition_of_two_sizes_rests_without_overlap() {
    let sc = scene(
        "size_distribution = [[1e-3, 0.5], [1.6e-3, 0.5]]",
        r#"kind = "fill"
height = "1 cm"
seed = 5
packing = "deposition""#,
    );
    let p = deposit(&sc, 2500, 5).unwrap();
    assert!(p.diameter.iter().any(|&d| d > 1.5e-3) && p.diameter.iter().any(|&d| d < 1.1e-3));
    let worst = check_packing(&sc, &p);
    assert!(worst < 1e-9, "worst overlap {worst:e} d");
}

/// Too many spheres for the box: a clear error, no panic.
#[test]
fn deposition_that_overflows_the_box_is_an_error() {
    let sc = scene(
        "",
        r#"kind = "fill"
height = "1 cm"
packing = "deposition""#,
    );
    let e = deposit(&sc, 40_000, 1).unwrap_err().to_string();
    assert!(e.contains("box top"), "{e}");
}

/// A deposited bed that is not fluidised next is settled without gas: the same count, all in
/// the box, at rest, compacted (its top no higher than the deposit's, by at most 10 %).
#[test]
fn deposited_bed_settles_without_gas() {
    let mut sc = scene(
        "",
        r#"kind = "fill"
height = "1 cm"
seed = 2
settle_time = "0.06 s"
packing = "deposition""#,
    );
    sc.particles.diameter = 2e-3;
    sc.particles.k_n = 10000.0;
    let n = (0.6 * 0.02 * 0.02 * 0.01 / (PI / 6.0 * 8e-9)).round() as usize;
    let raw = deposit(&sc, n, 2).unwrap();
    let bed = hotbed::dem::bed::build_bed(&sc, None).unwrap();
    assert_eq!(bed.len(), n);
    let top = |p: &Particles| p.x.iter().map(|x| x[2]).fold(0.0f64, f64::max);
    let (t0, t1) = (top(&raw), top(&bed));
    assert!(t1 <= t0 && t1 > 0.9 * t0, "top {t0} -> {t1}");
    assert!(bed.v.iter().all(|v| *v == [0.0; 3]));
    for x in &bed.x {
        assert!(
            x.iter()
                .zip([0.02, 0.02, 0.05])
                .all(|(&c, l)| c > 0.0 && c < l),
            "{x:?}"
        );
    }
    assert_ne!(bed.x, raw.x, "settled");
}

/// A deposited bed that the preparation fluidises next is handed over as deposited (it settles
/// in the gas that carries it), and its bed key says so.
#[test]
fn deposited_bed_fluidised_next_is_not_settled_without_gas() {
    let mut sc = hotbed::presets::scene_b(3, 900, 17.55).unwrap();
    let key_lattice = hotbed::export::bed_key(&sc);
    let hotbed::scene::Bed::Fill {
        height, packing, ..
    } = &mut sc.particles.bed
    else {
        panic!("the preset fills its bed")
    };
    *packing = hotbed::scene::Packing::Deposition;
    let h = *height;
    let v = PI / 6.0 * 27e-9;
    let n = (0.6 * sc.domain.lx * sc.domain.ly * h / v).round() as usize;
    let bed = hotbed::dem::bed::build_bed(&sc, None).unwrap();
    let raw = deposit(&sc, n, 1).unwrap();
    assert_eq!(bed.x, raw.x);
    let key_fluidised = hotbed::export::bed_key(&sc);
    sc.preparation.as_mut().unwrap().fluidize = false;
    let key_settled = hotbed::export::bed_key(&sc);
    assert!(key_lattice != key_fluidised && key_fluidised != key_settled);
}
