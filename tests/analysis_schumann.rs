//! Schumann/Anzelius analytic packed-bed solution and the fine 1-D solver converging to it.

use hotbed::analysis::bessel::{i0, i0e};
use hotbed::analysis::packed_bed_1d::{solve, Scheme};
use hotbed::analysis::schumann::{anzelius_j, gunn_h, PackedBed, VelocityReading};

/// Scene A (seed Table 1): water through copper spheres, 0.1 m/s read as superficial.
fn scene_a() -> PackedBed {
    let mut bed = PackedBed {
        eps: 0.4935,
        u: 0.1,
        reading: VelocityReading::Superficial,
        d: 3.95e-3,
        rho: 1000.0,
        cp: 4187.0,
        rho_p: 8400.0,
        cp_p: 385.0,
        h: 1.0,
    };
    bed.h = bed.gunn_h(1e-3, 0.5);
    bed
}

#[test]
fn limits_at_inlet_and_at_the_front() {
    for &v in &[0.0f64, 1e-3, 0.5, 2.0, 10.0, 80.0, 700.0] {
        // Solid at the inlet: 1 - J(eta, 0) = 1 - e^-eta; fluid at the front: J(xi, 0) = e^-xi.
        let e = (-v).exp();
        assert!(
            (1.0 - anzelius_j(v, 0.0) - (1.0 - e)).abs() < 1e-14,
            "eta = {v}"
        );
        assert!((anzelius_j(v, 0.0) - e).abs() < 1e-14 * e.max(1e-300) + 1e-300);
        assert_eq!(anzelius_j(0.0, v), 1.0);
    }
    let bed = scene_a();
    let t = 1.7;
    let eta = bed.eta(0.0, t);
    assert!((bed.solid_theta(0.0, t) - (1.0 - (-eta).exp())).abs() < 1e-14);
    let z = 0.3;
    let t_front = z / bed.u_interstitial();
    let xi = bed.xi(z);
    assert!((bed.fluid_theta(z, t_front) - (-xi).exp()).abs() < 1e-14);
    assert_eq!(bed.fluid_theta(z, 0.99 * t_front), 0.0);
    assert_eq!(bed.solid_theta(z, 0.99 * t_front), 0.0);
}

#[test]
fn sum_identity_holds_everywhere() {
    // J(x,y) + J(y,x) = 1 + e^{-x-y} I0(2 sqrt(xy)) = 1 + i0e(2 sqrt(xy)) e^{-(sqrt x - sqrt y)^2}.
    let vals = [
        0.0, 1e-4, 0.3, 1.0, 4.5, 17.0, 99.0, 450.0, 2000.0, 4999.0, 1e4,
    ];
    let mut worst = 0.0f64;
    for &x in &vals {
        for &y in &vals {
            let lhs = anzelius_j(x, y) + anzelius_j(y, x);
            let rhs = 1.0 + i0e(2.0 * (x * y).sqrt()) * (-(x.sqrt() - y.sqrt()).powi(2)).exp();
            worst = worst.max((lhs - rhs).abs());
        }
    }
    // Gauss-Legendre on the smooth transformed integrand is exact to round-off; summing ~20
    // panels leaves a few ulps of 1.
    assert!(worst < 1e-13, "worst identity error {worst:e}");
}

#[test]
fn agrees_with_direct_integration_of_the_textbook_form() {
    // Independent check for moderate arguments, where e^-s I0(2 sqrt(ys)) does not overflow:
    // composite Simpson with 20000 intervals on s in [0, x] (error ~ h^4 f'''' ~ 1e-14).
    for &(x, y) in &[(0.5, 0.2), (3.0, 5.0), (12.0, 8.0), (25.0, 30.0)] {
        let n = 20000;
        let h = x / n as f64;
        let f = |s: f64| (-s).exp() * i0(2.0 * (y * s).sqrt());
        let mut sum = f(0.0) + f(x);
        for m in 1..n {
            sum += if m % 2 == 1 { 4.0 } else { 2.0 } * f(m as f64 * h);
        }
        let direct = 1.0 - (-y).exp() * sum * h / 3.0;
        assert!((anzelius_j(x, y) - direct).abs() < 1e-10, "J({x},{y})");
    }
}

#[test]
fn large_arguments_give_a_step_at_x_equals_y_and_stay_finite() {
    for &y in &[400.0f64, 2500.0, 1e4] {
        let ry = y.sqrt();
        // The integrand is a unit-width Gaussian in r = sqrt(s) about sqrt(y): 5 widths away
        // J is within erfc(5)/2 ~ 8e-13 (plus O(1/sqrt y) skew) of its limits 1 and 0.
        assert!(anzelius_j((ry - 5.0).powi(2), y) > 1.0 - 1e-9);
        assert!(anzelius_j((ry + 5.0).powi(2), y) < 1e-9);
        // Centre: J(y, y) = (1 + i0e(2y))/2 -> 1/2 + 1/(2 sqrt(4 pi y)) (1 + 1/(16 y) + ...).
        let jc = anzelius_j(y, y);
        let excess = (jc - 0.5) * 2.0 * (4.0 * std::f64::consts::PI * y).sqrt();
        assert!((excess - 1.0).abs() < 1.0 / (8.0 * y), "J(y,y) = {jc}");
        // Monotone decreasing in x across the step.
        let mut last = 1.0;
        for m in 0..=100 {
            let x = (ry - 6.0 + 0.12 * m as f64).powi(2);
            let j = anzelius_j(x, y);
            assert!(j <= last + 1e-15, "not monotone at x = {x}, y = {y}");
            last = j;
        }
    }
    for a in 0..=50 {
        for b in 0..=50 {
            let (x, y) = (100.0 * a as f64, 100.0 * b as f64);
            let j = anzelius_j(x, y);
            assert!(
                j.is_finite() && (0.0..=1.0).contains(&j),
                "J({x},{y}) = {j}"
            );
        }
    }
}

#[test]
fn gunn_h_for_scene_a() {
    // Hand value: Re = rho U d / mu = 395, Pr = 8.374, Pr^(1/3) = 2.0306, Re^0.2 = 3.3063,
    // Re^0.7 = 65.70; Nu = 3.2828 (1 + 0.7*3.3063*2.0306) + 0.43793*65.70*2.0306 = 77.09;
    // h = Nu k / d = 9758 W/m2K.
    let bed = scene_a();
    assert!((bed.h - 9758.0).abs() < 10.0, "h = {}", bed.h);
    // Particles moving with the gas: no slip, Nu from the first term only.
    let h0 = gunn_h(0.4935, 1000.0, 0.0, 3.95e-3, 1e-3, 0.5, 4187.0);
    assert!((h0 - 3.2828 * 0.5 / 3.95e-3).abs() < 0.1);
    println!("{}; Gunn h = {:.1} W/m2K", bed.reading_note(), bed.h);
}

/// Max error of the 1-D solver against Schumann on the solid and fluid profiles at t.
fn max_error(bed: &PackedBed, nz: usize, scheme: Scheme, t: f64) -> f64 {
    let p = &solve(bed, 1.0, nz, scheme, &[t]).unwrap()[0];
    p.z.iter()
        .enumerate()
        .map(|(i, &z)| {
            let es = (p.solid[i] - bed.solid_theta(z, t)).abs();
            let ef = (p.fluid[i] - bed.fluid_theta(z, t)).abs();
            es.max(ef)
        })
        .fold(0.0, f64::max)
}

#[test]
fn one_d_solver_converges_to_schumann() {
    let bed = scene_a();
    // t = 6 s: the fluid front (u = 0.203 m/s) has left the 1 m bed, so the solution in the bed
    // is smooth; the thermal front (0.112 m/s) sits at z ~ 0.67 m.
    let t = 6.0;
    let upwind = Scheme::Upwind { courant: 0.5 };
    let e: Vec<f64> = [100, 200, 400]
        .iter()
        .map(|&n| max_error(&bed, n, upwind, t))
        .collect();
    let p1 = (e[0] / e[1]).log2();
    let p2 = (e[1] / e[2]).log2();
    println!("upwind c=0.5 errors {e:?}, orders {p1:.3} {p2:.3}");
    assert!((0.8..1.2).contains(&p2), "upwind order {p2}");
    // Upwind's leading error is the numerical diffusion D = u dz (1-c)/2, so e ~ C dz. The
    // front's width is set by the exchange (unit width in sqrt(xi): ~2 sqrt(xi) ~ 7 in xi, ~0.4 m), a
    // few hundred cells; C = e * nz ~ 3 on the coarser grids, so 400 cells must be under 1 %
    // of the temperature span (the first-order Richardson estimate from 200 cells is 0.76 %).
    assert!(e[2] < 0.01, "upwind max error {}", e[2]);

    let c: Vec<f64> = [100, 200, 400]
        .iter()
        .map(|&n| max_error(&bed, n, Scheme::Characteristics, t))
        .collect();
    let q = (c[1] / c[2]).log2();
    println!("characteristics errors {c:?}, order {q:.3}");
    assert!((1.7..2.3).contains(&q), "characteristics order {q}");
    assert!(c[2] < 1e-3);
}

#[test]
fn one_d_solver_keeps_the_fluid_front_sharp_and_conserves_energy() {
    // Before the fluid front leaves the bed, characteristics keep the step at z = u t exactly.
    let bed = scene_a();
    let nz = 200;
    let dz = 1.0 / nz as f64;
    let t = 100.0 * dz / bed.u_interstitial(); // front exactly at cell face 100
    let p = &solve(&bed, 1.0, nz, Scheme::Characteristics, &[t]).unwrap()[0];
    assert!(p.fluid[100..].iter().all(|&v| v == 0.0));
    assert!(p.fluid[99] > 0.0);
    // Energy: inflow of fluid enthalpy U rho Cp t (theta_in = 1, nothing has left yet) equals
    // the bed content sum (C_f theta + C_s theta_p) dz.
    let c_f = bed.eps * bed.rho * bed.cp;
    let c_s = (1.0 - bed.eps) * bed.rho_p * bed.cp_p;
    let stored: f64 = p
        .fluid
        .iter()
        .zip(&p.solid)
        .map(|(f, s)| (c_f * f + c_s * s) * dz)
        .sum();
    let inflow = bed.u_superficial() * bed.rho * bed.cp * t;
    assert!((stored / inflow - 1.0).abs() < 1e-12);
    assert!(solve(&bed, 1.0, 10, Scheme::Upwind { courant: 1.5 }, &[1.0]).is_err());
}
