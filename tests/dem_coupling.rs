//! DEM-gas coupling verification: terminal settling, lumped heating, conservation of the
//! particle <-> grid mapping (solid volume, drag momentum, heat) and the wall mirror.

use hotbed::dem::contact::ContactModel;
use hotbed::dem::drag::{drag_coefficient, DragModel, ErgunWenYu};
use hotbed::dem::linear_spring::LinearSpringDashpot;
use hotbed::dem::{DemParams, DemSolver, GasFields, Kernel, Particles};
use hotbed::grid::Grid;
use hotbed::scene::Integrator;
use std::f64::consts::PI;

fn params(size: [f64; 3], dt: f64, gravity: [f64; 3], cp: f64) -> DemParams {
    DemParams {
        contact: ContactModel::LinearSpringDashpot(LinearSpringDashpot::new(
            1e4, 3212.7, 0.97, 0.33, 0.1,
        )),
        drag: DragModel::ErgunWenYu(ErgunWenYu),
        integrator: Integrator::Euler,
        dt,
        gravity,
        size,
        skin: 0.0003,
        cp,
        damping: 0.0,
    }
}

/// Terminal settling of a 2 mm glass sphere in still water (Re ~ 500: the Wen-Yu branch).
/// Expected v_t from (rho_p - rho) g pi d^3/6 = C_D (pi d^2/8) rho v^2 by bisection, with C_D of
/// MODEL.md at Re = rho v d / mu. The gas pressure is hydrostatic (buoyancy through -V grad p; the
/// finite difference of a linear field is exact). The particle porosity is 1 - 2.6e-5 (one sphere
/// in a 1.6e-4 m3 cell), which changes the Wen-Yu drag by eps^-1.65 ~ 4e-5 and Re by 3e-5; the run
/// lasts > 15 relaxation times (transient < 1e-6). Tolerance 1e-3 on v_t.
#[test]
fn terminal_settling_velocity() {
    let (d, rho_p, rho, mu, g) = (0.002, 2526.0, 1000.0, 1e-3, 9.81);
    let size = [0.04, 0.04, 0.4];
    let grid = Grid::new([1, 1, 4], size);
    let mut p = Particles::default();
    p.push([0.02, 0.02, 0.38], d, rho_p, 300.0, false);
    let dt = 1e-5;
    let mut s = DemSolver::with_params(
        params(size, dt, [0.0, 0.0, -g], 840.0),
        p,
        Kernel::new(grid, 1.0).unwrap(),
    )
    .unwrap();
    let mut gas = GasFields::uniform(4, [0.0; 3], 1e5, 300.0, rho, mu, 0.6, 4187.0);
    for c in 0..4 {
        let z = grid.centre(0, 0, c)[2];
        gas.p[c] = 1e5 - rho * g * z;
    }
    let weight = (rho_p - rho) * g * PI / 6.0 * d.powi(3);
    let resid = |v: f64| {
        let re = rho * v * d / mu;
        drag_coefficient(re) * PI * d * d / 8.0 * rho * v * v - weight
    };
    let (mut lo, mut hi) = (1e-6, 10.0);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if resid(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let v_t = 0.5 * (lo + hi);
    for _ in 0..3000 {
        s.advance(10.0 * dt, Some(&gas)).unwrap();
    }
    let v = -s.particles.v[0][2];
    println!(
        "terminal velocity {v:.6} m/s, expected {v_t:.6} m/s (Re = {:.0}), eps_a = {:.7}",
        rho * v_t * d / mu,
        s.gas.eps[0]
    );
    assert!((v - v_t).abs() < 1e-3 * v_t);
}

/// Lumped heating of a fixed particle in gas at fixed temperature: T_gas - T_a decays as
/// exp(-t/tau), tau = rho_p Cp_p d/(6 h), h = Nu k_f/d with Gunn's Nu at the particle's porosity
/// and Re (air at 0.5 m/s past the sphere). The exponential-exact step reproduces the exponential
/// to round-off: tolerance 1e-9 relative on the temperature difference after 2 tau.
#[test]
fn lumped_heating() {
    let (d, rho_p, cp_p) = (0.002, 2526.0, 840.0);
    let (rho, mu, k_f, cp) = (1.17, 1.85e-5, 0.026, 1010.0);
    let size = [0.02, 0.02, 0.02];
    let grid = Grid::new([2, 2, 2], size);
    let mut p = Particles::default();
    p.push([0.007, 0.011, 0.009], d, rho_p, 300.0, true);
    let u = 0.5;
    let t_gas = 400.0;
    let gas = GasFields::uniform(8, [u, 0.0, 0.0], 1e5, t_gas, rho, mu, k_f, cp);
    let mut s = DemSolver::with_params(
        params(size, 1e-5, [0.0; 3], cp_p),
        p,
        Kernel::new(grid, 1.0).unwrap(),
    )
    .unwrap();
    let _ = s.coupling_fields(&gas, 1e-3);
    let eps = s.gas_at_particles(&gas).eps[0];
    let re = eps * rho * u * d / mu;
    let pr = mu * cp / k_f;
    let nu = (7.0 - 10.0 * eps + 5.0 * eps * eps) * (1.0 + 0.7 * re.powf(0.2) * pr.powf(1.0 / 3.0))
        + (1.33 - 2.4 * eps + 1.2 * eps * eps) * re.powf(0.7) * pr.powf(1.0 / 3.0);
    let h = nu * k_f / d;
    let tau = rho_p * cp_p * d / (6.0 * h);
    let h_macro = 1e-3;
    let n = (2.0 * tau / h_macro).round() as usize;
    for _ in 0..n {
        let _ = s.coupling_fields(&gas, h_macro);
        s.advance(h_macro, Some(&gas)).unwrap();
    }
    let t = n as f64 * h_macro;
    let expect = (t_gas - 300.0) * (-t / tau).exp();
    let got = t_gas - s.particles.temperature[0];
    println!(
        "tau = {tau:.3} s (Nu = {nu:.3}, Re = {re:.1}): dT = {got:.9} K, expected {expect:.9} K"
    );
    assert!((got - expect).abs() < 1e-9 * expect);
    assert_eq!(
        s.particles.x[0],
        [0.007, 0.011, 0.009],
        "a fixed particle moved"
    );
}

/// Random particles on a 4 x 3 x 5 grid: the mapping conserves solid volume, drag momentum and
/// heat to round-off (weights sum to 1 per particle; tolerance 1e-12 relative), and one
/// gas-first macro step conserves gas + particle enthalpy to round-off.
#[test]
fn mapping_conserves_volume_momentum_heat() {
    let size = [0.04, 0.03, 0.05];
    let grid = Grid::new([4, 3, 5], size);
    let vc = grid.cell_volume();
    for kw in [1.0, 1.5, 2.0] {
        let mut p = Particles::default();
        let mut rng = hotbed::dem::bed::Rng(3);
        for k in 0..300 {
            let d = 0.001 + 0.001 * rng.uniform();
            // A jittered 10 x 6 x 5 lattice: no overlaps, cells unevenly covered.
            let ijk = [k % 10, (k / 10) % 6, k / 60];
            let sp = [0.004, 0.005, 0.01];
            let x: [f64; 3] = std::array::from_fn(|a| {
                (ijk[a] as f64 + 0.5) * sp[a] + 0.001 * (rng.uniform() - 0.5)
            });
            p.push(x, d, 2526.0, 300.0 + 100.0 * rng.uniform(), false);
            p.v[k] = std::array::from_fn(|_| rng.uniform() - 0.5);
        }
        let mut gas = GasFields::uniform(60, [0.0; 3], 1e5, 300.0, 1.2, 1.8e-5, 0.026, 1010.0);
        for c in 0..60 {
            for a in 0..3 {
                gas.u[a][c] = (c as f64 * 0.37 + a as f64).sin();
            }
            gas.t[c] = 300.0 + 50.0 * (c as f64 * 0.11).cos();
            gas.rho[c] = 1.0 + 0.2 * (c as f64 * 0.5).sin().abs();
            gas.p[c] = 1e5 + 10.0 * c as f64;
        }
        let mut s = DemSolver::with_params(
            params(size, 2e-6, [0.0; 3], 840.0),
            p,
            Kernel::new(grid, kw).unwrap(),
        )
        .unwrap();
        let dtm = 2e-4;
        let f = s.coupling_fields(&gas, dtm);
        // The interpolation the fields' drag and heat rates used (the same bits).
        let at = s.gas_at_particles(&gas).clone();
        let pp = &s.particles;
        let v_solid: f64 = (0..pp.len()).map(|i| pp.volume(i)).sum();
        let v_map: f64 = f.porosity.iter().map(|e| (1.0 - e) * vc).sum();
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
        assert!(
            rel(v_map, v_solid) < 1e-12,
            "solid volume {v_map} vs {v_solid}"
        );
        // Drag momentum: gas gets sum_c V_c (alpha - beta u); the particles get sum_a B_a (u_a - v_a).
        let drag = ErgunWenYu;
        let mut f_particles = [0.0; 3];
        let mut heat_a = 0.0;
        let mut heat_t = 0.0;
        for i in 0..pp.len() {
            use hotbed::dem::drag::DragLaw;
            let slip: [f64; 3] = std::array::from_fn(|a| at.u[i][a] - pp.v[i][a]);
            let sn = slip.iter().map(|x| x * x).sum::<f64>().sqrt();
            let b = pp.volume(i)
                * drag.beta_per_solid(at.eps[i], at.rho[i], 1.8e-5, sn, pp.diameter[i]);
            for (f, sl) in f_particles.iter_mut().zip(slip) {
                *f += b * sl;
            }
            heat_a += s.heat_rate[i];
            heat_t += s.heat_rate[i] * pp.temperature[i];
        }
        for (a, f_part) in f_particles.iter().enumerate() {
            let gas_side: f64 = (0..60)
                .map(|c| vc * (f.alpha[a][c] - f.beta[c] * gas.u[a][c]))
                .sum();
            let scale: f64 = (0..60).map(|c| vc * f.beta[c]).sum();
            assert!(
                (gas_side + f_part).abs() < 1e-12 * scale,
                "drag momentum axis {a}: gas {gas_side} particles {f_part}"
            );
        }
        let hc: f64 = f.heat_coeff.iter().map(|x| x * vc).sum();
        let hs: f64 = f.heat_source.iter().map(|x| x * vc).sum();
        assert!(rel(hc, heat_a) < 1e-12 && rel(hs, heat_t) < 1e-12);
        // Gas-first step: the gas takes Q = heat_source - heat_coeff T^{n+1} (any T^{n+1}), the
        // particles then advance with the same weights: total enthalpy change is zero.
        let mut gas1 = gas.clone();
        for c in 0..60 {
            gas1.t[c] = 350.0 + 20.0 * (c as f64).sin();
        }
        let gas_gain: f64 = (0..60)
            .map(|c| vc * dtm * (f.heat_source[c] - f.heat_coeff[c] * gas1.t[c]))
            .sum();
        let t0: Vec<(u32, f64)> = (0..pp.len())
            .map(|i| (pp.id[i], pp.temperature[i]))
            .collect();
        s.advance(dtm, Some(&gas1)).unwrap();
        // Sum of m Cp (T^{n+1} - T^n) by id; the floor is the rounding of each stored T^{n+1}
        // (half an ulp of T: 1.2e-16 T), summed over the particles.
        let idx = s.index_of_id();
        let mut dp = 0.0;
        let mut floor = 0.0;
        for (id, t_old) in t0 {
            let i = idx[id as usize];
            let mcp = s.particles.mass[i] * 840.0;
            dp += mcp * (s.particles.temperature[i] - t_old);
            floor += mcp * t_old * 2.3e-16;
        }
        println!(
            "kernel {kw}: particle enthalpy change {dp:.9e} J, gas {gas_gain:.9e} J (floor {floor:.1e})"
        );
        assert!(
            (dp + gas_gain).abs() < floor + 1e-12 * dp.abs(),
            "enthalpy {dp} vs {gas_gain}"
        );
    }
}

/// A uniform cubic lattice filling the box, two lattice spacings per cell: with the wall mirror
/// every cell (wall cells included) gets the same porosity, 1 - 8 V_p / V_c, to round-off.
#[test]
fn wall_mirror_unbiased_porosity() {
    let s_lat = 0.005;
    let n = 8;
    let size = [n as f64 * s_lat; 3];
    let grid = Grid::new([n / 2; 3], size);
    let mut p = Particles::default();
    let d = 0.004;
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let x = [
                    (i as f64 + 0.5) * s_lat,
                    (j as f64 + 0.5) * s_lat,
                    (k as f64 + 0.5) * s_lat,
                ];
                p.push(x, d, 8400.0, 300.0, true);
            }
        }
    }
    let s = DemSolver::with_params(
        params(size, 1e-5, [0.0; 3], 385.0),
        p,
        Kernel::new(grid, 1.0).unwrap(),
    )
    .unwrap();
    let eps = s.porosity();
    let expect = 1.0 - 8.0 * PI / 6.0 * d.powi(3) / grid.cell_volume();
    for (c, e) in eps.iter().enumerate() {
        assert!(
            (e - expect).abs() < 1e-12,
            "cell {c}: porosity {e} vs {expect}"
        );
    }
}
