//! DEM contact verification against analytic results (MODEL.md section 7):
//! binary normal collisions (restitution, contact time), oblique wall impact (gross sliding and
//! sticking), energy conservation without damping.

use hotbed::dem::contact::ContactModel;
use hotbed::dem::linear_spring::LinearSpringDashpot;
use hotbed::dem::{DemParams, DemSolver, Kernel, Particles};
use hotbed::grid::Grid;
use hotbed::scene::Integrator;

const D: f64 = 0.002;
const RHO_P: f64 = 2526.0;
const K_N: f64 = 1.0e4;

fn law(e_n: f64, beta_0: f64, friction: f64, clip: bool) -> LinearSpringDashpot {
    let pi2 = std::f64::consts::PI.powi(2);
    let k_t = 2.0 / 7.0 * K_N * (pi2 + beta_0.ln().powi(2)) / (pi2 + e_n.ln().powi(2));
    let mut l = LinearSpringDashpot::new(K_N, k_t, e_n, beta_0, friction);
    l.clip = clip;
    l
}

fn solver(p: Particles, l: LinearSpringDashpot, dt: f64, integ: Integrator) -> DemSolver {
    solver_model(p, ContactModel::LinearSpringDashpot(l), dt, integ)
}

fn solver_model(p: Particles, contact: ContactModel, dt: f64, integ: Integrator) -> DemSolver {
    let size = [0.02, 0.02, 0.02];
    let params = DemParams {
        contact,
        drag: hotbed::dem::drag::DragModel::ErgunWenYu(hotbed::dem::drag::ErgunWenYu),
        integrator: integ,
        dt,
        gravity: [0.0; 3],
        size,
        skin: 0.15 * D,
        cp: 840.0,
        damping: 0.0,
    };
    let kernel = Kernel::new(Grid::new([1, 1, 1], size), 1.0).unwrap();
    DemSolver::with_params(params, p, kernel).unwrap()
}

fn mass() -> f64 {
    RHO_P * std::f64::consts::PI / 6.0 * D * D * D
}

/// Run a collision until the contact force has been on and is off again; returns the number of
/// steps with a non-zero contact force.
fn collide(s: &mut DemSolver) -> usize {
    let mut on = 0;
    for _ in 0..200_000 {
        s.step().unwrap();
        let touching = s.particles.force.iter().any(|f| *f != [0.0; 3]);
        if touching {
            on += 1;
        } else if on > 0 {
            return on;
        }
    }
    panic!("no collision ended");
}

/// Normal collisions, particle-particle (m_eff = m/2) and particle-wall (m_eff = m).
///
/// Unclipped law: e and t_c = sqrt(m_eff/k_n) sqrt(pi^2 + ln^2 e) are the analytic values of the
/// damped oscillator. Clipped law (the default): the force ends when it would turn attractive, at
/// t*, and the realised restitution is e* (LinearSpringDashpot::clipped_restitution).
/// Tolerance: with dt = t_c/200 the contact start and end are resolved to one step and the
/// first-order schemes err by O(dt/t_c) in the impulse: 2 dt/t_c = 1 % on times and on e.
#[test]
fn normal_restitution_and_contact_time() {
    let m = mass();
    for integ in [Integrator::Euler, Integrator::VelocityVerlet] {
        for e in [0.5, 0.9, 0.97] {
            for clip in [false, true] {
                for wall in [false, true] {
                    let l = law(e, 0.33, 0.0, clip);
                    let m_eff = if wall { m } else { 0.5 * m };
                    let t_c = {
                        use hotbed::dem::contact::ContactLaw;
                        l.contact_time(m_eff)
                    };
                    let (e_expect, t_expect) = if clip {
                        l.clipped_restitution(m_eff)
                    } else {
                        (e, t_c)
                    };
                    let dt = t_c / 200.0;
                    let mut p = Particles::default();
                    let v0 = 1.0;
                    if wall {
                        p.push([0.01, 0.01, 0.5 * D + 1e-5], D, RHO_P, 300.0, false);
                        p.v[0] = [0.0, 0.0, -v0];
                    } else {
                        p.push([0.01 - 0.5 * D - 1e-5, 0.01, 0.01], D, RHO_P, 300.0, false);
                        p.push([0.01 + 0.5 * D + 1e-5, 0.01, 0.01], D, RHO_P, 300.0, false);
                        p.v[0] = [0.5 * v0, 0.0, 0.0];
                        p.v[1] = [-0.5 * v0, 0.0, 0.0];
                    }
                    let mut s = solver(p, l.clone(), dt, integ);
                    let steps = collide(&mut s);
                    let id = s.index_of_id();
                    let e_real = if wall {
                        s.particles.v[id[0]][2] / v0
                    } else {
                        (s.particles.v[id[1]][0] - s.particles.v[id[0]][0]) / v0
                    };
                    let t_real = steps as f64 * dt;
                    println!(
                        "{integ:?} e={e} clip={clip} wall={wall}: e_real={e_real:.5} (expect \
                         {e_expect:.5}, nominal {e}), t={t_real:.4e} (expect {t_expect:.4e})"
                    );
                    let tol = 2.0 * dt / t_c;
                    assert!(
                        (e_real - e_expect).abs() < tol * e_expect,
                        "restitution {e_real} vs {e_expect}"
                    );
                    assert!(
                        (t_real - t_expect).abs() < tol * t_expect,
                        "contact time {t_real} vs {t_expect}"
                    );
                }
            }
        }
    }
}

/// Polydisperse pair: a 2 mm and a 3 mm sphere head-on (m_eff = m1 m2/(m1 + m2)), and each of
/// them against the wall, unclipped e = 0.9 so that the damped-oscillator values are exact:
/// restitution e and t_c = sqrt(m_eff/k_n) sqrt(pi^2 + ln^2 e), same tolerance as above
/// (2 dt/t_c with dt = t_c/200 of the lightest contact). The relative velocity is measured
/// along the line of centres, which the unequal radii shift off the box centre.
#[test]
fn unequal_spheres_restitution_and_contact_time() {
    use hotbed::dem::contact::ContactLaw;
    let (d1, d2) = (D, 1.5 * D);
    let m = |d: f64| RHO_P * std::f64::consts::PI / 6.0 * d * d * d;
    let l = law(0.9, 0.33, 0.0, false);
    let pair = m(d1) * m(d2) / (m(d1) + m(d2));
    let dt = l.contact_time(pair.min(m(d1))) / 200.0;
    for integ in [Integrator::Euler, Integrator::VelocityVerlet] {
        // Head-on pair.
        let mut p = Particles::default();
        p.push(
            [0.01 - 0.5 * d1 - 1e-5, 0.01, 0.01],
            d1,
            RHO_P,
            300.0,
            false,
        );
        p.push(
            [0.01 + 0.5 * d2 + 1e-5, 0.01, 0.01],
            d2,
            RHO_P,
            300.0,
            false,
        );
        p.v[0] = [0.6, 0.0, 0.0];
        p.v[1] = [-0.4, 0.0, 0.0];
        let mut s = solver(p, l.clone(), dt, integ);
        let steps = collide(&mut s);
        let id = s.index_of_id();
        let e_real = (s.particles.v[id[1]][0] - s.particles.v[id[0]][0]) / 1.0;
        let t_c = l.contact_time(pair);
        let tol = 2.0 * dt / l.contact_time(pair.min(m(d1)));
        println!(
            "{integ:?} pair: e {e_real:.5}, t {:.4e} vs {t_c:.4e}",
            steps as f64 * dt
        );
        assert!(
            (e_real - 0.9).abs() < tol * 0.9,
            "pair restitution {e_real}"
        );
        assert!(
            (steps as f64 * dt - t_c).abs() < tol * t_c,
            "pair contact time"
        );
        // Momentum is exchanged exactly (Newton's third law per pair force).
        let mom = m(d1) * s.particles.v[id[0]][0] + m(d2) * s.particles.v[id[1]][0];
        let mom0 = m(d1) * 0.6 - m(d2) * 0.4;
        assert!(
            (mom - mom0).abs() < 1e-12 * m(d2),
            "momentum {mom} vs {mom0}"
        );
        // Each size against the floor.
        for d in [d1, d2] {
            let mut p = Particles::default();
            p.push([0.01, 0.01, 0.5 * d + 1e-5], d, RHO_P, 300.0, false);
            p.v[0] = [0.0, 0.0, -1.0];
            let mut s = solver(p, l.clone(), dt, integ);
            let steps = collide(&mut s);
            let e_real = s.particles.v[0][2];
            let t_c = l.contact_time(m(d));
            assert!(
                (e_real - 0.9).abs() < tol * 0.9,
                "wall restitution {e_real}, d {d}"
            );
            assert!(
                (steps as f64 * dt - t_c).abs() < tol * t_c,
                "wall contact time, d {d}"
            );
        }
    }
}

/// Oblique impact on the bottom wall (Chung & Ooi 2011 style).
///
/// Gross sliding (tan(theta) = 3 > 3.5 mu (1+e) = 0.69): the friction force is mu F_n at every
/// step, so the tangential impulse is exactly mu times the normal impulse m (1 + e') V_n with the
/// realised e' = V_n'/V_n: V_t' = V_t - mu (1+e') V_n and R w' = 2.5 mu (1+e') V_n (spin sense:
/// rolling forward, w_y > 0 for motion along +x). Both hold to round-off (tolerance 1e-9).
///
/// Sticking (tan(theta) = 0.002): the tangential spring-dashpot has the same period as the normal
/// contact (the seed's k_t with the sphere's tangential mass 2/7 m), so the contact-point slip
/// velocity c = V_t - R w_y reverses to -beta_0 c while the contact sticks. Sticking from the
/// first step needs eta_t c < mu eta_n V_n (the normal force starts at eta_n V_n), i.e.
/// c < 0.0097 m/s here, hence c = 0.002 m/s. It cannot be exact: at the end of the contact the
/// clipped F_n -> 0 and the Coulomb limit is reached briefly, and the steps err by O(dt/t_c) = 1 %.
/// Bound: c'/c within 0.03 of -beta_0, with a sign change and |c'| < |c|.
/// Both tangential models: against a wall the contact plane never turns, so the LIGGGHTS
/// history (projected spring, Coulomb on the spring force) must give the same two limits.
#[test]
fn oblique_wall_impact() {
    let m = mass();
    let r = 0.5 * D;
    let mu = 0.1;
    let e = 0.97;
    let v_n = 1.0;
    use hotbed::scene::Tangential;
    let cases = [Integrator::Euler, Integrator::VelocityVerlet]
        .into_iter()
        .flat_map(|i| [Tangential::Rescaled, Tangential::LiggghtsHistory].map(|t| (i, t)));
    for (integ, tangential) in cases {
        // Gross sliding.
        let l = law(e, 0.33, mu, true);
        let t_c = {
            use hotbed::dem::contact::ContactLaw;
            l.contact_time(m)
        };
        let dt = t_c / 100.0;
        let v_t = 3.0;
        let mut p = Particles::default();
        p.push([0.002, 0.01, r + 1e-6], D, RHO_P, 300.0, false);
        p.v[0] = [v_t, 0.0, -v_n];
        let mut s = solver_model(p, ContactModel::new(tangential, l), dt, integ);
        collide(&mut s);
        let v = s.particles.v[0];
        let w = s.particles.w[0];
        let e_real = v[2] / v_n;
        let vt_expect = v_t - mu * (1.0 + e_real) * v_n;
        let rw_expect = 2.5 * mu * (1.0 + e_real) * v_n;
        println!(
            "{integ:?} {tangential:?} sliding: V_t'={:.6} (expect {vt_expect:.6}), R w'={:.6} (expect {rw_expect:.6}), e'={e_real:.5}",
            v[0],
            r * w[1]
        );
        assert!((v[0] - vt_expect).abs() < 1e-9 * v_t);
        assert!((r * w[1] - rw_expect).abs() < 1e-9 * rw_expect.abs().max(1e-3));
        assert!(w[0].abs() < 1e-12 && w[2].abs() < 1e-12 && v[1].abs() < 1e-12);

        // Sticking.
        let beta_0 = 0.33;
        let l = law(e, beta_0, mu, true);
        let v_t = 0.002;
        let mut p = Particles::default();
        p.push([0.002, 0.01, r + 1e-6], D, RHO_P, 300.0, false);
        p.v[0] = [v_t, 0.0, -v_n];
        let mut s = solver_model(p, ContactModel::new(tangential, l), dt, integ);
        collide(&mut s);
        let v = s.particles.v[0];
        let w = s.particles.w[0];
        let c0 = v_t;
        let c1 = v[0] - r * w[1];
        println!(
            "{integ:?} {tangential:?} sticking: c'/c = {:.4} (beta_0 = {beta_0})",
            c1 / c0
        );
        assert!(c1 / c0 < 0.0 && c1.abs() < c0.abs());
        assert!((c1 / c0 + beta_0).abs() < 0.03, "c'/c = {}", c1 / c0);
    }
}

/// A wall friction of its own (`particles.wall_friction`): the gross-sliding wall impact above
/// follows the wall's mu_w = 0.3 (V_t' = V_t - mu_w (1+e') V_n to round-off), while two spheres
/// in the same solver follow the particles' mu_p = 0.1. The spheres meet head-on at +-V_n along
/// z, both spinning about y at R w = 3 m/s, so their contact points slide past each other at
/// 6 m/s without moving apart sideways: each gets the tangential impulse mu_p m (1+e') V_n,
/// V_x' = -+ mu_p (1+e') V_n (sliding throughout). The sideways drift, up to mu_p (1+e) V_n t_c,
/// tilts the normal by up to that over d, which adds its own sideways push: relative to the
/// friction's mu_p, an error of at most V_n t_c / d (1+e) = 0.7 % at V_n = 0.1 m/s (tolerance 1 %;
/// mu_w would give 3 times the impulse).
#[test]
fn wall_friction_of_its_own() {
    let m_p = 0.1;
    let m_w = 0.3;
    let e = 0.97;
    let v_n = 1.0;
    let v_t = 3.0;
    let r = 0.5 * D;
    let l = law(e, 0.33, m_p, true).with_wall_friction(m_w);
    let t_c = {
        use hotbed::dem::contact::ContactLaw;
        l.contact_time(0.5 * mass())
    };
    let dt = t_c / 100.0;
    // The wall.
    let mut p = Particles::default();
    p.push([0.002, 0.01, r + 1e-6], D, RHO_P, 300.0, false);
    p.v[0] = [v_t, 0.0, -v_n];
    let mut s = solver(p, l.clone(), dt, Integrator::Euler);
    collide(&mut s);
    let v = s.particles.v[0];
    let e_real = v[2] / v_n;
    let expect = v_t - m_w * (1.0 + e_real) * v_n;
    println!(
        "wall: V_t' = {:.6} (expect {expect:.6} with mu_w = {m_w})",
        v[0]
    );
    assert!((v[0] - expect).abs() < 1e-9 * v_t);
    // Two spheres, normal along z, far from every wall.
    let mut p = Particles::default();
    p.push([0.01, 0.01, 0.01 - r - 1e-6], D, RHO_P, 300.0, false);
    p.push([0.01, 0.01, 0.01 + r + 1e-6], D, RHO_P, 300.0, false);
    let v_n = 0.1;
    p.v[0] = [0.0, 0.0, v_n];
    p.v[1] = [0.0, 0.0, -v_n];
    p.w[0] = [0.0, v_t / r, 0.0];
    p.w[1] = [0.0, v_t / r, 0.0];
    let mut s = solver(p, l, dt, Integrator::Euler);
    collide(&mut s);
    let v = s.particles.v[0];
    let e_real = -v[2] / v_n;
    let expect = -m_p * (1.0 + e_real) * v_n;
    println!(
        "pair: V_x' = {:.6} (expect {expect:.6} with mu_p = {m_p}), e' = {e_real:.4}",
        v[0]
    );
    assert!((v[0] - expect).abs() < 1e-2 * expect.abs());
    assert!((s.particles.v[1][0] + v[0]).abs() < 1e-12);
}

/// No damping (e = 1), no friction: 20 particles in a box, no gravity, 1e5 velocity-Verlet steps
/// of t_c/50. Verlet is symplectic for the conservative spring: the energy error stays bounded
/// (O((dt/t_c)^2) = 4e-4 at worst during a contact, with contacts a small part of the time),
/// so the relative drift of kinetic + elastic energy must stay below 1e-3.
#[test]
fn energy_bounded_without_damping() {
    let l = law(1.0, 1.0, 0.0, true);
    let m = mass();
    let t_c = {
        use hotbed::dem::contact::ContactLaw;
        l.contact_time(0.5 * m)
    };
    let mut p = Particles::default();
    let mut rng = hotbed::dem::bed::Rng(42);
    for k in 0..20 {
        let (i, j, l) = (k % 3, (k / 3) % 3, k / 9);
        let x = [
            0.004 + 0.006 * i as f64,
            0.004 + 0.006 * j as f64,
            0.004 + 0.006 * l as f64,
        ];
        p.push(x, D, RHO_P, 300.0, false);
        p.v[k] = std::array::from_fn(|_| rng.uniform() - 0.5);
    }
    let mut s = solver(p, l, t_c / 50.0, Integrator::VelocityVerlet);
    let energy = |s: &DemSolver| {
        let p = &s.particles;
        let mut pe = 0.0;
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let d: f64 = (0..3)
                    .map(|a| (p.x[i][a] - p.x[j][a]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                let ov = D - d;
                if ov > 0.0 {
                    pe += 0.5 * K_N * ov * ov;
                }
            }
            for a in 0..3 {
                for gap in [p.x[i][a], 0.02 - p.x[i][a]] {
                    let ov = 0.5 * D - gap;
                    if ov > 0.0 {
                        pe += 0.5 * K_N * ov * ov;
                    }
                }
            }
        }
        s.kinetic_energy() + pe
    };
    let e0 = energy(&s);
    let mut worst: f64 = 0.0;
    for k in 0..100_000 {
        s.step().unwrap();
        if k % 1000 == 999 {
            worst = worst.max((energy(&s) - e0).abs() / e0);
        }
    }
    let collisions = s.list.builds;
    println!("energy drift {worst:.3e} over 1e5 steps ({collisions} list builds)");
    assert!(
        collisions > 20,
        "too few rebuilds: the particles barely moved"
    );
    assert!(worst < 1e-3);
}

/// Too hard an impact for the stiffness: two spheres meeting at 20 m/s overlap by about
/// v sqrt(m_eff/k_n) = 0.45 d > 5 % d. The step is refused with an error naming both particles
/// and the time, and the overlap found is reported.
#[test]
fn excessive_overlap_is_an_error_naming_the_pair() {
    let l = law(0.9, 0.33, 0.1, true);
    let dt = {
        use hotbed::dem::contact::ContactLaw;
        l.contact_time(0.5 * mass()) / 50.0
    };
    let mut p = Particles::default();
    p.push([0.01 - 0.5 * D - 1e-6, 0.01, 0.01], D, RHO_P, 300.0, false);
    p.push([0.01 + 0.5 * D + 1e-6, 0.01, 0.01], D, RHO_P, 300.0, false);
    p.v[0] = [10.0, 0.0, 0.0];
    p.v[1] = [-10.0, 0.0, 0.0];
    let mut s = solver(p, l, dt, Integrator::Euler);
    let e = (0..1000)
        .find_map(|_| s.step().err())
        .expect("the overlap limit was never hit");
    let msg = e.to_string();
    assert!(
        msg.contains("particle 0 overlaps particle 1") && msg.contains("t = "),
        "{msg}"
    );
    assert!(s.max_overlap_ratio > 0.05, "{}", s.max_overlap_ratio);
}
