//! The parallel DEM force pass: chunks that keep every pair inside one chunk or the next, and
//! results that are bit-identical for any number of threads, through list rebuilds, re-sorts and
//! both integrators.

use hotbed::dem::contact::ContactModel;
use hotbed::dem::linear_spring::LinearSpringDashpot;
use hotbed::dem::{DemParams, DemSolver, Kernel, Particles};
use hotbed::grid::Grid;
use hotbed::scene::Integrator;

const D: f64 = 0.002;
const RHO_P: f64 = 2526.0;

/// 6000 particles on a 20 x 10 x 30 lattice at 1.02 d with pseudo-random velocities up to
/// 0.5 m/s, falling in a closed box: dense enough for many contacts, lively enough for rebuilds.
fn solver(integrator: Integrator) -> DemSolver {
    solver_mix(integrator, false)
}

/// The same lattice; with `mixed`, every third particle has 1.4 d (a polydisperse bed: bins are
/// sized by the largest, pairs carry m_eff and r_i + r_j of their own sizes).
fn solver_mix(integrator: Integrator, mixed: bool) -> DemSolver {
    let size = if mixed {
        [0.06, 0.03, 0.1]
    } else {
        [0.05, 0.025, 0.08]
    };
    let mut p = Particles::default();
    let mut seed: u64 = 12345;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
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
    let kernel = Kernel::new(Grid::new([4, 2, 6], size), 1.0).unwrap();
    DemSolver::with_params(params, p, kernel).unwrap()
}

/// Steps on a pool of `threads`; the final state (positions, velocities, spins, springs, in id
/// order), the number of rebuilds and the fewest chunks seen.
fn run(threads: usize, integrator: Integrator, mixed: bool) -> (Vec<u64>, u64, usize) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut s = solver_mix(integrator, mixed);
        let mut fewest = usize::MAX;
        for _ in 0..400 {
            s.step().unwrap();
            assert!(s.list.chunks_valid(), "a pair reaches past the next chunk");
            fewest = fewest.min(s.list.chunks());
        }
        let id = s.index_of_id();
        let p = &s.particles;
        let mut bits = Vec::new();
        for &i in &id {
            for v in p.x[i].iter().chain(&p.v[i]).chain(&p.w[i]) {
                bits.push(v.to_bits());
            }
        }
        for xi in &s.list.xi {
            bits.extend(xi.iter().map(|c| c.to_bits()));
        }
        (bits, s.list.builds, fewest)
    })
}

#[test]
fn any_thread_count_gives_the_same_bits() {
    for (integrator, mixed) in [
        (Integrator::Euler, false),
        (Integrator::VelocityVerlet, false),
        (Integrator::Euler, true),
    ] {
        let (a, builds, chunks) = run(1, integrator, mixed);
        // The test is only worth its name if the two-colour split and the rebuilds happen.
        assert!(
            chunks >= 4,
            "{integrator:?} mixed {mixed}: only {chunks} chunks"
        );
        assert!(
            builds >= 3,
            "{integrator:?} mixed {mixed}: only {builds} builds"
        );
        for threads in [2, 3] {
            let (b, _, _) = run(threads, integrator, mixed);
            assert!(
                a == b,
                "{integrator:?} mixed {mixed}: 1 and {threads} threads differ"
            );
        }
    }
}

/// Velocity Verlet inside a communication step does the next step's opening kick and drift in
/// the same pass as the closing kick: `advance` over 10 DEM steps must give exactly the bits of
/// 10 separate `step` calls.
#[test]
fn fused_verlet_steps_match_single_steps() {
    let mut a = solver(Integrator::VelocityVerlet);
    let mut b = solver(Integrator::VelocityVerlet);
    let dt = a.params.dt;
    for _ in 0..30 {
        a.advance(10.0 * dt, None).unwrap();
        for _ in 0..10 {
            b.step().unwrap();
        }
    }
    assert!(b.list.builds >= 3, "only {} list builds", b.list.builds);
    let bits = |s: &DemSolver| -> Vec<u64> {
        let p = &s.particles;
        s.index_of_id()
            .iter()
            .flat_map(|&i| {
                p.x[i]
                    .iter()
                    .chain(&p.v[i])
                    .chain(&p.w[i])
                    .chain(&p.force[i])
            })
            .map(|v| v.to_bits())
            .collect()
    };
    assert!(bits(&a) == bits(&b), "fused and single Verlet steps differ");
}
