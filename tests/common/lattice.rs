//! A lively lattice of particles in a closed box, shared by the parallel and decomposed DEM
//! tests.
#![allow(dead_code)]

use hotbed::dem::contact::ContactModel;
use hotbed::dem::linear_spring::LinearSpringDashpot;
use hotbed::dem::{DemParams, DemSolver, Kernel, Particles};
use hotbed::grid::Grid;
use hotbed::scene::Integrator;

pub const D: f64 = 0.002;
pub const RHO_P: f64 = 2526.0;

/// Pseudo-random numbers in [-0.5, 0.5) (a 64-bit LCG, reproducible everywhere).
pub fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    }
}

/// 6000 particles on a 20 x 10 x 30 lattice at 1.02 d with pseudo-random velocities up to
/// 0.5 m/s, falling in a closed box: dense enough for many contacts, lively enough for rebuilds.
pub fn solver(integrator: Integrator) -> DemSolver {
    solver_mix(integrator, false)
}

/// The same lattice; with `mixed`, every third particle has 1.4 d (a polydisperse bed: bins are
/// sized by the largest, pairs carry m_eff and r_i + r_j of their own sizes).
pub fn solver_mix(integrator: Integrator, mixed: bool) -> DemSolver {
    let size = if mixed {
        [0.06, 0.03, 0.1]
    } else {
        [0.05, 0.025, 0.08]
    };
    let mut p = Particles::default();
    let mut rnd = uniform(12345);
    // Spacing 1.02 d, or 1.42 d for the mixed bed so that no pair starts overlapping.
    let s = if mixed { 1.42 * D } else { 1.02 * D };
    for k in 0..30 {
        for j in 0..10 {
            for i in 0..20 {
                let x = [
                    0.75 * D + s * i as f64,
                    0.75 * D + s * j as f64,
                    0.75 * D + s * k as f64,
                ];
                let n = p.len();
                let d = if mixed && n % 3 == 0 { 1.4 * D } else { D };
                p.push(x, d, RHO_P, 300.0, false);
                p.v[n] = [rnd(), rnd(), rnd()];
            }
        }
    }
    in_box(integrator, p, size, [4, 2, 6])
}

/// 6000 particles on a 60 x 10 x 10 lattice in a box wider than tall (0.14 x 0.025 x 0.03 m),
/// as lively as [`solver`]: the sort, and a decomposed run's slabs, go across x.
pub fn solver_wide(integrator: Integrator) -> DemSolver {
    let size = [0.14, 0.025, 0.03];
    let mut p = Particles::default();
    let mut rnd = uniform(54321);
    let s = 1.02 * D;
    for k in 0..10 {
        for j in 0..10 {
            for i in 0..60 {
                let x = [
                    0.75 * D + s * i as f64,
                    0.75 * D + s * j as f64,
                    0.75 * D + s * k as f64,
                ];
                let n = p.len();
                p.push(x, D, RHO_P, 300.0, false);
                p.v[n] = [rnd(), rnd(), rnd()];
            }
        }
    }
    in_box(integrator, p, size, [12, 2, 3])
}

/// A solver for particles `p` in a closed box of `size` with a kernel grid of `cells`: glass,
/// k_n 1e4 N/m, e_n 0.9, dt 5 us, skin 0.15 d.
fn in_box(integrator: Integrator, p: Particles, size: [f64; 3], cells: [usize; 3]) -> DemSolver {
    let params = DemParams {
        contact: ContactModel::LinearSpringDashpot(LinearSpringDashpot::new(
            1.0e4, 3212.7, 0.9, 0.33, 0.3,
        )),
        drag: hotbed::dem::drag::DragModel::ErgunWenYu(hotbed::dem::drag::ErgunWenYu),
        integrator,
        dt: 5.0e-6,
        gravity: [0.0, 0.0, -9.81],
        size,
        skin: 0.15 * D,
        cp: 840.0,
        damping: 0.0,
    };
    let kernel = Kernel::new(Grid::new(cells, size), 1.0).unwrap();
    DemSolver::with_params(params, p, kernel).unwrap()
}
