//! The parallel DEM force pass: chunks that keep every pair inside one chunk or the next, and
//! results that are bit-identical for any number of threads, through list rebuilds, re-sorts and
//! both integrators.

mod common;

use hotbed::dem::batch::ContactPath;
use hotbed::dem::contact::ContactModel;
use hotbed::dem::isa::ForceIsa;
use hotbed::dem::linear_spring::LinearSpringDashpot;
use hotbed::dem::DemSolver;
use hotbed::scene::Integrator;

use common::lattice::{solver, solver_mix, uniform};

/// Steps on a pool of `threads`; the final state (positions, velocities, spins, springs, in id
/// order), the number of rebuilds and the fewest chunks seen.
fn run(threads: usize, integrator: Integrator, mixed: bool) -> (Vec<u64>, u64, usize) {
    run_path(threads, integrator, mixed, ContactPath::Auto)
}

/// [`run`] with the contact law by `path`.
fn run_path(
    threads: usize,
    integrator: Integrator,
    mixed: bool,
    path: ContactPath,
) -> (Vec<u64>, u64, usize) {
    run_isa(threads, integrator, mixed, path, ForceIsa::Auto)
}

/// [`run_path`] with the force pass's compiled copy `isa`.
fn run_isa(
    threads: usize,
    integrator: Integrator,
    mixed: bool,
    path: ContactPath,
    isa: ForceIsa,
) -> (Vec<u64>, u64, usize) {
    run_with(threads, integrator, mixed, |s| {
        s.set_contact_path(path);
        s.set_force_isa(isa);
    })
}

/// [`run`] with the solver set up by `setup` first.
fn run_with(
    threads: usize,
    integrator: Integrator,
    mixed: bool,
    setup: impl Fn(&mut DemSolver) + Send + Sync,
) -> (Vec<u64>, u64, usize) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut s = solver_mix(integrator, mixed);
        setup(&mut s);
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

/// The contact law's lane stages (`hotbed::dem::batch`: vectorised with AVX-512 where the CPU
/// has it, else the same loop unvectorised) give the bits of the scalar stages: walls, one size
/// and two sizes (pair constants per contact), sliding and sticking contacts (friction 0.3,
/// velocities up to 0.5 m/s), rebuilds and 2 threads. The default path is the lanes exactly
/// where the CPU has AVX-512.
#[test]
fn contact_lanes_give_the_scalar_bits() {
    use hotbed::dem::batch::has_lanes;
    let mut s = solver(Integrator::Euler);
    assert_eq!(s.contact_lanes(), has_lanes());
    s.set_contact_path(ContactPath::Lanes);
    assert!(s.contact_lanes());
    s.set_contact_path(ContactPath::Scalar);
    assert!(!s.contact_lanes());
    if !has_lanes() {
        eprintln!("this CPU has no AVX-512F: the lane stages run their loop unvectorised");
    }
    for (integrator, mixed) in [
        (Integrator::Euler, false),
        (Integrator::VelocityVerlet, false),
        (Integrator::Euler, true),
    ] {
        for threads in [1, 2] {
            let (a, builds, _) = run_path(threads, integrator, mixed, ContactPath::Lanes);
            assert!(builds >= 3, "only {builds} builds");
            let (b, _, _) = run_path(threads, integrator, mixed, ContactPath::Scalar);
            assert!(
                a == b,
                "{integrator:?} mixed {mixed}, {threads} threads: lanes and scalar differ"
            );
        }
    }
}

/// The force pass's x86-64-v3 copy (`hotbed::dem::isa`: AVX2 and FMA enabled, no fused
/// multiply-add formed) gives the bits of the baseline copy, on both contact paths, both
/// integrators, two sizes and 2 threads. The default is the v3 copy exactly where the CPU has it.
#[test]
fn force_isa_copies_give_the_same_bits() {
    use hotbed::dem::isa::has_v3;
    let mut s = solver(Integrator::Euler);
    assert_eq!(s.force_isa().v3(), has_v3());
    s.set_force_isa(ForceIsa::Baseline);
    assert!(!s.force_isa().v3());
    if !has_v3() {
        eprintln!("this CPU has no x86-64-v3: both runs take the baseline copy");
    }
    for (integrator, mixed, path) in [
        (Integrator::Euler, false, ContactPath::Scalar),
        (Integrator::VelocityVerlet, false, ContactPath::Scalar),
        (Integrator::Euler, true, ContactPath::Scalar),
        (Integrator::Euler, false, ContactPath::Lanes),
    ] {
        for threads in [1, 2] {
            let (a, builds, _) = run_isa(threads, integrator, mixed, path, ForceIsa::Auto);
            assert!(builds >= 3, "only {builds} builds");
            let (b, _, _) = run_isa(threads, integrator, mixed, path, ForceIsa::Baseline);
            assert!(
                a == b,
                "{integrator:?} mixed {mixed} {path:?}, {threads} threads: v3 and baseline differ"
            );
        }
    }
}

/// The LIGGGHTS tangential history law (`particles.tangential = "liggghts_history"`) keeps the
/// force pass's guarantees: the same bits for 1, 2 and 3 threads and on both contact paths,
/// through rebuilds, two sizes and both integrators; and it is another law (the state differs
/// from the rescaled law's after 400 steps with friction 0.3).
#[test]
fn the_liggghts_tangential_law_gives_the_same_bits_on_any_thread_count() {
    let liggghts = |path: ContactPath| {
        move |s: &mut DemSolver| {
            let l = s.params.contact.spring_dashpot().clone();
            s.params.contact = ContactModel::new(hotbed::scene::Tangential::LiggghtsHistory, l);
            s.set_contact_path(path);
        }
    };
    for (integrator, mixed) in [
        (Integrator::Euler, false),
        (Integrator::VelocityVerlet, false),
        (Integrator::Euler, true),
    ] {
        let (a, builds, _) = run_with(1, integrator, mixed, liggghts(ContactPath::Scalar));
        assert!(builds >= 3, "only {builds} builds");
        for (threads, path) in [
            (2, ContactPath::Scalar),
            (3, ContactPath::Scalar),
            (1, ContactPath::Lanes),
            (2, ContactPath::Lanes),
        ] {
            let (b, _, _) = run_with(threads, integrator, mixed, liggghts(path));
            assert!(
                a == b,
                "{integrator:?} mixed {mixed}: {threads} threads {path:?} differ"
            );
        }
        let (r, _, _) = run(1, integrator, mixed);
        assert!(
            a != r,
            "{integrator:?} mixed {mixed}: the same state as the rescaled law"
        );
    }
}

/// `force_lane` (the law without branches, what the lanes run) gives `force_pair`'s bits on
/// contacts through every branch: clipped normal force, no spring yet, a spring already in the
/// tangent plane or along the normal, sticking, sliding, and no tangential force at all.
#[test]
fn force_lane_matches_force_pair() {
    use hotbed::dem::contact::{ContactInput, ContactLaw};
    let law = LinearSpringDashpot::new(1.0e4, 3212.7, 0.9, 0.33, 0.3);
    let mut rnd = uniform(99);
    let (mut slid, mut stuck, mut clipped) = (0, 0, 0);
    for case in 0..20_000 {
        let a = [rnd(), rnd(), rnd()];
        let len = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        let n = [a[0] / len, a[1] / len, a[2] / len];
        let m_eff = 1.0e-5 * (1.0 + rnd());
        let c = ContactInput {
            overlap: 1.0e-5 * (0.5 + rnd()),
            v_n: 0.5 * rnd(),
            v_t: match case % 5 {
                4 => [0.0; 3],
                _ => [0.3 * rnd(), 0.3 * rnd(), 0.3 * rnd()],
            },
            n,
            m_eff,
            dt: 5.0e-6,
        };
        let xi = match case % 5 {
            0 => [0.0; 3],
            1 => {
                // In the tangent plane already: x . n is 0 or rounds near it.
                let b = [rnd(), rnd(), rnd()];
                let bn = b[0] * n[0] + b[1] * n[1] + b[2] * n[2];
                [
                    1e-5 * (b[0] - bn * n[0]),
                    1e-5 * (b[1] - bn * n[1]),
                    1e-5 * (b[2] - bn * n[2]),
                ]
            }
            // Along the normal: nothing is left in the tangent plane (or only rounding).
            3 => [1e-5 * n[0], 1e-5 * n[1], 1e-5 * n[2]],
            4 => [0.0; 3],
            _ => [1e-5 * rnd(), 1e-5 * rnd(), 1e-5 * rnd()],
        };
        let pair = law.pair(m_eff);
        let mut s = xi;
        let (f_n, f_t) = law.force_pair(&c, &pair, &mut s);
        let (g_n, g_t, t) = law.force_lane(&c, &pair, xi);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&[f_n]), bits(&[g_n]), "case {case}: F_n");
        assert_eq!(bits(&f_t), bits(&g_t), "case {case}: F_t");
        assert_eq!(bits(&s), bits(&t), "case {case}: spring");
        let ft = (f_t[0] * f_t[0] + f_t[1] * f_t[1] + f_t[2] * f_t[2]).sqrt();
        clipped += (f_n == 0.0) as usize;
        if ft > 0.0 && ft >= 0.3 * f_n * (1.0 - 1e-9) {
            slid += 1;
        } else {
            stuck += 1;
        }
    }
    // Every branch was taken often.
    assert!(
        slid > 1000 && stuck > 1000 && clipped > 100,
        "slid {slid}, stuck {stuck}, clipped {clipped}"
    );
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
