//! The CFD-DEM coupling checked term by term against MODEL.md sections 1-3 and 7, through the
//! solvers' own code paths (the DEM's mapping and force pass, the gas solver's step):
//!
//! 1. A fixed bed of real (fixed) DEM particles, mapped by the DEM, in the real gas solver:
//!    the steady pressure gradient is Ergun's, with the viscous (150) and the inertial (1.75)
//!    coefficient extracted separately from creeping and Re ~ 300 runs at each porosity.
//! 2. One particle in a uniform flow and a linear pressure field: the force the DEM applies is
//!    beta V/(1-eps) (u - v) - V grad p, each term separately, on both drag branches and for
//!    two kernel widths.
//! 3. Momentum: the particles' drag equals the gas's drag sink (alpha - beta u) summed over the
//!    cells, and the gas solver's step removes exactly that; over a full macro step the two
//!    differ only by the explicit time lag of the coupling (bounded from the measured changes).
//!
//! Physical parameters are the paper's (Table 2, Scene B: 3 mm glass, rho_p 2526, air 1.17
//! kg/m3 at 300 K, mu 1.8e-5 Pa s, u_bg 1.45 m/s, dt_fluid 2.5e-5 s, dt_DEM 2.5e-6 s).

#![allow(clippy::needless_range_loop)]
mod gas_common;

use gas_common::scene;
use hotbed::dem::contact::ContactModel;
use hotbed::dem::drag::{DragModel, ErgunWenYu};
use hotbed::dem::linear_spring::LinearSpringDashpot;
use hotbed::dem::{DemParams, DemSolver, GasFields, Kernel, Particles};
use hotbed::gas::{GasSolver, GasState};
use hotbed::grid::Grid;
use hotbed::scene::Integrator;
use std::f64::consts::PI;

/// Air at 300 K (Table 2) and glass (Scene B).
const RHO: f64 = 1.17;
const MU: f64 = 1.8e-5;
const K_F: f64 = 0.026;
const CP: f64 = 1010.0;
const RHO_P: f64 = 2526.0;
const CP_P: f64 = 840.0;
const P0: f64 = 101325.0;
const EPS_M: f64 = f64::EPSILON;

/// DEM settings: Scene B's 3 mm contact law (k_n 19000, k_t 6104.1), no gravity (the terms
/// under test are isolated), the DEM step `dt`.
fn dem_params(size: [f64; 3], dt: f64) -> DemParams {
    DemParams {
        contact: ContactModel::LinearSpringDashpot(LinearSpringDashpot::new(
            19000.0, 6104.1, 0.97, 0.33, 0.1,
        )),
        drag: DragModel::ErgunWenYu(ErgunWenYu),
        integrator: Integrator::Euler,
        dt,
        gravity: [0.0; 3],
        size,
        skin: 0.0003,
        cp: CP_P,
        damping: 0.0,
    }
}

/// MODEL.md section 2, written out here independently of src/dem/drag.rs: beta \[kg/(m3 s)\].
fn beta_model(eps: f64, slip: f64, d: f64) -> f64 {
    if eps < 0.8 {
        150.0 * (1.0 - eps).powi(2) * MU / (eps * d * d) + 1.75 * (1.0 - eps) * RHO * slip / d
    } else {
        let re = eps * RHO * slip * d / MU;
        let cd = if re < 1000.0 {
            24.0 / re * (1.0 + 0.15 * re.powf(0.687))
        } else {
            0.44
        };
        0.75 * cd * eps * (1.0 - eps) * RHO * slip * eps.powf(-2.65) / d
    }
}

/// The gas solver's fields as the DEM unit receives them (cell-centred interstitial velocity).
fn gas_fields(gas: &GasSolver) -> GasFields {
    let mut g = GasFields::uniform(gas.grid().cells(), [0.0; 3], P0, 300.0, RHO, MU, K_F, CP);
    g.u = std::array::from_fn(|a| gas.velocity(a));
    g.p = gas.pressure();
    g.t = gas.temperature();
    g.rho = gas.density();
    g
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

// ------------------------------------------------------------------------------------------
// 1. Fixed bed: Ergun's pressure drop through the whole chain.
// ------------------------------------------------------------------------------------------

/// A column one cell across (the DEM kernel and the gas are then exactly 1-D: on an axis of
/// one cell every particle weighs 1 in it) and `NZ` cells high, filled from bottom to top with
/// a body-centred tetragonal lattice of fixed spheres of diameter `d`: square layers of 2 x 2
/// spheres at spacing a = 1.05 d, alternate layers shifted by (a/2, a/2), layer spacing c
/// chosen for the porosity `eps` (1 - eps = V/(a^2 c)), four layers per cell. With the wall
/// mirror the mapped porosity is then the lattice's in every cell, ends included.
const NZ: usize = 16;
const LAYERS_PER_CELL: usize = 4;

struct BedRun {
    eps_mapped: f64,
    beta_mid: f64,
    dpdz: f64,
    dpdz_spread: f64,
}

fn fixed_bed(d: f64, eps: f64, u_sup: f64) -> BedRun {
    let v_p = PI / 6.0 * d.powi(3);
    let a = 1.05 * d;
    let c = v_p / ((1.0 - eps) * a * a);
    // No two spheres overlap: in-layer a, next layer sqrt(a^2/2 + c^2), second next 2c.
    assert!(a >= d && (0.5 * a * a + c * c).sqrt() >= d && 2.0 * c >= d);
    let lx = 2.0 * a;
    let dz = LAYERS_PER_CELL as f64 * c;
    let lz = NZ as f64 * dz;
    let mut p = Particles::default();
    for k in 0..NZ * LAYERS_PER_CELL {
        let z = (k as f64 + 0.5) * c;
        let off = if k % 2 == 0 { 0.25 } else { 0.75 };
        for j in 0..2 {
            for i in 0..2 {
                let x = [(i as f64 + off) * a, (j as f64 + off) * a, z];
                p.push(x, d, RHO_P, 300.0, true);
            }
        }
    }
    let grid = Grid::new([1, 1, NZ], [lx, lx, lz]);
    let dt = 2.5e-5;
    let mut dem = DemSolver::with_params(
        dem_params([lx, lx, lz], dt / 10.0),
        p,
        Kernel::new(grid, 1.0).unwrap(),
    )
    .unwrap();
    let sc = scene(&format!(
        r#"
[time]
t_end = 1
dt_fluid = {dt}
dem_substeps = 10
[domain]
lx = {lx}
ly = {lx}
lz = {lz}
cells = [1, 1, {NZ}]
[gas]
model = "constant_density"
density = {RHO}
viscosity = {MU}
conductivity = {K_F}
cp = {CP}
temperature = 300
pressure = {P0}
energy = false
gravity = [0, 0, 0]
tolerance = 1e-10
initial_velocity = [0, 0, {u_sup}]
[gas.boundaries]
x_min = {{ kind = "free_slip" }}
x_max = {{ kind = "free_slip" }}
y_min = {{ kind = "free_slip" }}
y_max = {{ kind = "free_slip" }}
z_min = {{ kind = "inflow", velocity = [0, 0, {u_sup}], temperature = 300 }}
z_max = {{ kind = "pressure_outlet", pressure = {P0} }}
"#
    ));
    let mut gas = GasSolver::new(&sc).unwrap();
    // The coupled loop as the DEM-first scheme runs it: the DEM maps beta from the gas it last
    // received, the gas steps with it. With a constant density the 1-D continuity fixes
    // u = U/eps after the first step, so the state is steady after a few; 12 steps.
    let (k1, k2) = (3, NZ - 4);
    let mut last = f64::NAN;
    let mut dpdz = f64::NAN;
    let mut spread = 0.0;
    let mut cf = None;
    for _ in 0..12 {
        let gf = gas_fields(&gas);
        let f = dem.coupling_fields(&gf, dt);
        gas.set_coupling(&f).unwrap();
        gas.step(dt).unwrap();
        let pr = gas.pressure();
        last = dpdz;
        dpdz = (pr[k1] - pr[k2]) / ((k2 - k1) as f64 * dz);
        // every face of the measured stretch carries the same gradient
        spread = (k1..k2)
            .map(|k| ((pr[k] - pr[k + 1]) / dz - dpdz).abs())
            .fold(0.0, f64::max);
        cf = Some(f);
    }
    assert!(
        (dpdz - last).abs() <= 1e-12 * dpdz,
        "not steady: {last} -> {dpdz}"
    );
    let cf = cf.unwrap();
    // The middle cells: cells k1 - 1 ..= k2 + 1 carry the faces measured; their beta comes
    // from particles whose stencils see only interior cell velocities (U/eps exactly).
    let eps_mapped = cf.porosity[NZ / 2];
    for k in 0..NZ {
        assert!(
            (cf.porosity[k] - eps).abs() < 1e-12,
            "cell {k}: mapped porosity {} vs lattice {eps}",
            cf.porosity[k]
        );
    }
    let beta_mid = cf.beta[NZ / 2];
    let u_cell = gas.velocity(2);
    for k in k1 - 1..=k2 + 1 {
        assert!((u_cell[k] - u_sup / eps).abs() <= 1e-8 * u_sup / eps);
        assert!((cf.beta[k] - beta_mid).abs() <= 1e-8 * beta_mid);
    }
    BedRun {
        eps_mapped,
        beta_mid,
        dpdz,
        dpdz_spread: spread,
    }
}

/// Ergun's viscous and inertial coefficients A, B of -dp/dz = A U + B U^2 (MODEL.md 7).
fn ergun_ab(eps: f64, d: f64) -> (f64, f64) {
    (
        150.0 * (1.0 - eps).powi(2) * MU / (eps.powi(3) * d * d),
        1.75 * (1.0 - eps) * RHO / (eps.powi(3) * d),
    )
}

/// Tolerance: in the uniform middle of the column the discrete steady balance on a face is
/// eps (p_L - p_R)/dz = beta u exactly (no convection or viscous term for a uniform u, beta
/// the mapped Ergun value at eps and slip U/eps, both to round-off), so what is left is the
/// gas solve: the ICCG residual 1e-12 (1e-2 x tolerance 1e-10) of a pressure ~1e5 Pa, i.e.
/// ~1e-7 Pa on the pressures, against the 5e-2 Pa (creeping) to 1e4 Pa differences measured:
/// relative 1e-6 covers it with margin. The extraction of A and B from two runs divides by
/// U2 - U1 ~ U2, so their errors are of the same order: 1e-6 as well. The interstitial
/// velocity is U/eps to the pressure solve's continuity residual (measured 2e-10 relative),
/// so the cell velocities and the mapped beta (linear in the slip) are checked at 1e-8.
#[test]
fn fixed_bed_reproduces_ergun_viscous_and_inertial_terms() {
    let d = 0.003;
    // Creeping (Re_p = rho U d / mu = 0.49: the 150 term is > 99 % of the drop), an
    // intermediate Re_p = 58 and Scene B's u_bg 1.45 m/s (Re_p = 283: the 1.75 term dominates).
    let (u1, um, u2) = (2.5e-3, 0.3, 1.45);
    let tol = 1e-6;
    let mut worst: f64 = 0.0;
    for eps in [0.40, 0.45, 0.55] {
        let (a, b) = ergun_ab(eps, d);
        let mut g = [0.0; 3];
        for (n, u) in [u1, um, u2].into_iter().enumerate() {
            let r = fixed_bed(d, eps, u);
            let (visc, inert) = (a * u, b * u * u);
            let ergun = visc + inert;
            let rel = (r.dpdz - ergun) / ergun;
            println!(
                "eps {eps:.2} (mapped {:.15}), U {u:.4} m/s, Re_p {:.2}: -dp/dz = {:.9e} Pa/m, \
                 Ergun {ergun:.9e} (viscous {visc:.6e} = {:.2} %, inertial {inert:.6e}), \
                 rel. error {rel:.2e}; face spread {:.1e} Pa/m; beta {:.6e}",
                r.eps_mapped,
                RHO * u * d / MU,
                r.dpdz,
                100.0 * visc / ergun,
                r.dpdz_spread,
                r.beta_mid
            );
            // beta as the DEM mapped it: Ergun at the mapped porosity and the interstitial slip.
            let beta = beta_model(eps, u / eps, d);
            assert!(
                (r.beta_mid - beta).abs() <= 1e-8 * beta,
                "beta {} vs {beta}",
                r.beta_mid
            );
            assert!(rel.abs() <= tol, "eps {eps} U {u}: {} vs {ergun}", r.dpdz);
            assert!(r.dpdz_spread <= tol * r.dpdz);
            worst = worst.max(rel.abs());
            g[n] = r.dpdz;
        }
        // -dp/dz / U = A + B U at U1 and U2: the two coefficients separately.
        let b_fit = (g[2] / u2 - g[0] / u1) / (u2 - u1);
        let a_fit = g[0] / u1 - b_fit * u1;
        let (ra, rb) = ((a_fit - a) / a, (b_fit - b) / b);
        // The third run checks the quadratic law in between.
        let mid = a_fit * um + b_fit * um * um;
        let rm = (g[1] - mid) / mid;
        println!(
            "eps {eps:.2}: viscous coefficient A = {a_fit:.9e} (Ergun {a:.9e}, rel {ra:.2e}), \
             inertial B = {b_fit:.9e} (Ergun {b:.9e}, rel {rb:.2e}); U = {um} from A, B: rel {rm:.2e}"
        );
        assert!(ra.abs() <= tol && rb.abs() <= tol && rm.abs() <= tol);
    }
    println!("fixed bed: worst relative error of -dp/dz {worst:.2e}");
}

// ------------------------------------------------------------------------------------------
// 2. One particle: drag and pressure-gradient force through the DEM's force path.
// ------------------------------------------------------------------------------------------

/// The kernel of src/dem/coupling.rs's module doc, written out independently for a position
/// well inside the grid (no mirror): hat of half-width h cells sampled at the cell centres,
/// normalised. Returns (first cell, weights).
fn hat_weights(x: f64, dx: f64, h: f64) -> (i64, Vec<f64>) {
    let s = x / dx - 0.5;
    let lo = (s - h).floor() as i64;
    let hi = (s + h).ceil() as i64;
    let w: Vec<f64> = (lo..=hi)
        .map(|c| (1.0 - (c as f64 - s).abs() / h).max(0.0))
        .collect();
    let sum: f64 = w.iter().sum();
    (lo, w.into_iter().map(|v| v / sum).collect())
}

struct OneCase {
    name: &'static str,
    width: f64,
    dx: f64,
    /// position in cell-centre units from centre of cell 3 (each axis)
    frac: [f64; 3],
    wen_yu: bool,
}

/// One moving 3 mm glass sphere on an 8^3 grid (cells small enough for the Ergun branch,
/// larger for Wen-Yu), gas at a uniform velocity u and a linear pressure p0 + G.x, the
/// particle at velocity v. Compared: the porosity at the particle (1 - V/V_c sum_c w_c^2 for
/// a lone particle), the pressure force -V G, the drag beta V/(1-eps) (u - v) with beta from
/// MODEL.md at that porosity and |u - v|, and the total force the force pass stores (what the
/// integrator kicks with), and the velocity after one Euler DEM step.
///
/// Tolerances: the closures are the same formulas evaluated in another order, a few dozen
/// roundings including a powf: relative 1e-12. The pressure gradient is the central (or
/// one-sided) difference of a linear field, exact but for the rounding of p ~ 1e5 Pa: absolute
/// error 4 ulp(p0)/dx per axis, i.e. relative 4 eps_m p0/(|G| dx) (~4e-11 here).
#[test]
fn one_particle_feels_the_drag_and_pressure_force_of_the_equations() {
    let d: f64 = 0.003;
    let v_p = PI / 6.0 * d.powi(3);
    let cases = [
        OneCase {
            name: "hat 1, Ergun",
            width: 1.0,
            dx: 2.5e-3,
            frac: [0.2, 0.25, 0.15],
            wen_yu: false,
        },
        OneCase {
            name: "hat 1, Wen-Yu",
            width: 1.0,
            dx: 4.0e-3,
            frac: [0.4, 0.35, 0.3],
            wen_yu: true,
        },
        OneCase {
            name: "hat 2, Ergun",
            width: 2.0,
            dx: 1.5e-3,
            frac: [0.05, 0.1, 0.0],
            wen_yu: false,
        },
        OneCase {
            name: "hat 2, Wen-Yu",
            width: 2.0,
            dx: 2.5e-3,
            frac: [0.3, 0.45, 0.2],
            wen_yu: true,
        },
    ];
    // Gas velocity near a bubble's edge in the 3 mm bed, particle velocity, and a pressure
    // gradient of a fluidised bed's weight (rho_p (1-eps) g ~ 1.4e4 Pa/m) with side components.
    let u = [0.3, -0.2, 1.45 / 0.45];
    let v = [0.05, 0.1, -0.3];
    let grad = [200.0, -150.0, -1.36e4];
    for cs in cases {
        let n = 8;
        let size = [n as f64 * cs.dx; 3];
        let grid = Grid::new([n; 3], size);
        let x: [f64; 3] = std::array::from_fn(|a| (3.5 + cs.frac[a]) * cs.dx);
        let mut p = Particles::default();
        p.push(x, d, RHO_P, 300.0, false);
        p.v[0] = v;
        let dt = 2.5e-6;
        let mut s = DemSolver::with_params(
            dem_params(size, dt),
            p,
            Kernel::new(grid, cs.width).unwrap(),
        )
        .unwrap();
        let mut gas = GasFields::uniform(grid.cells(), u, P0, 300.0, RHO, MU, K_F, CP);
        for c in 0..grid.cells() {
            let (i, j, k) = grid.ijk(c);
            let xc = grid.centre(i, j, k);
            gas.p[c] = P0
                + (0..3)
                    .map(|a| grad[a] * (xc[a] - 0.5 * size[a]))
                    .sum::<f64>();
        }
        // Independent porosity at the particle.
        let mut sw2 = 1.0;
        for a in 0..3 {
            let (lo, w) = hat_weights(x[a], cs.dx, cs.width);
            assert!(
                lo >= 0 && lo + (w.len() as i64) <= n as i64,
                "stencil at a wall"
            );
            sw2 *= w.iter().map(|w| w * w).sum::<f64>();
        }
        let eps = 1.0 - v_p / grid.cell_volume() * sw2;
        assert_eq!(
            eps < 0.8,
            !cs.wen_yu,
            "{}: eps {eps} in the wrong branch",
            cs.name
        );
        let slip: [f64; 3] = std::array::from_fn(|a| u[a] - v[a]);
        let b = beta_model(eps, norm(slip), d) * v_p / (1.0 - eps);
        let f_drag: [f64; 3] = std::array::from_fn(|a| b * slip[a]);
        let f_p: [f64; 3] = std::array::from_fn(|a| -v_p * grad[a]);
        let at = s.gas_at_particles(&gas).clone();
        let rel_eps = (at.eps[0] - eps).abs() / eps;
        assert!(rel_eps <= 1e-12, "{}: eps {} vs {eps}", cs.name, at.eps[0]);
        for a in 0..3 {
            assert!((at.u[0][a] - u[a]).abs() <= 4.0 * EPS_M * u[a].abs());
        }
        s.compute_forces().unwrap();
        let f = s.particles.force[0];
        let fd: [f64; 3] = std::array::from_fn(|a| f[a] - at.pressure_force[0][a]);
        let (nd, np) = (norm(f_drag), norm(f_p));
        let mut err_d: f64 = 0.0;
        let mut err_p: f64 = 0.0;
        for a in 0..3 {
            err_d = err_d.max((fd[a] - f_drag[a]).abs() / nd);
            let tol_p = 4.0 * EPS_M * P0 / cs.dx * v_p + 1e-12 * f_p[a].abs();
            assert!(
                (at.pressure_force[0][a] - f_p[a]).abs() <= tol_p,
                "{} axis {a}: pressure force {} vs {}",
                cs.name,
                at.pressure_force[0][a],
                f_p[a]
            );
            err_p = err_p.max((at.pressure_force[0][a] - f_p[a]).abs() / np);
        }
        println!(
            "{}: eps_a {eps:.6} (solver {:.6}, rel {rel_eps:.1e}), |u-v| {:.4} m/s, \
             drag ({:.6e}, {:.6e}, {:.6e}) N rel err {err_d:.1e}, pressure force \
             ({:.6e}, {:.6e}, {:.6e}) N rel err {err_p:.1e}",
            cs.name,
            at.eps[0],
            norm(slip),
            fd[0],
            fd[1],
            fd[2],
            at.pressure_force[0][0],
            at.pressure_force[0][1],
            at.pressure_force[0][2]
        );
        assert!(err_d <= 1e-12, "{}: drag {fd:?} vs {f_drag:?}", cs.name);
        // The total the integrator uses, and one Euler step with it.
        let m = s.particles.mass[0];
        let total: [f64; 3] = std::array::from_fn(|a| f_drag[a] + f_p[a]);
        s.advance(dt, Some(&gas)).unwrap();
        for a in 0..3 {
            assert!(
                (f[a] - total[a]).abs() <= 1e-12 * norm(total) + 4.0 * EPS_M * P0 / cs.dx * v_p
            );
            let v1 = v[a] + dt * total[a] / m;
            let got = s.particles.v[0][a];
            assert!(
                (got - v1).abs() <= 1e-12 * (dt * norm(total) / m) + 2.0 * EPS_M * v1.abs(),
                "{} axis {a}: v after one step {got} vs {v1}",
                cs.name
            );
        }
    }
}

// ------------------------------------------------------------------------------------------
// 3. Momentum exchanged by drag.
// ------------------------------------------------------------------------------------------

/// Sum over the faces of the momentum the gas solver's step gave the gas from the coupling
/// source, per axis \[N s\]: with gravity 0 in a fully periodic box the discrete momentum
/// equation on a face (src/gas/momentum.rs, pressure.rs) is
/// `R u^{n+1} - M u^n = dt (alpha_f - beta_f u^{n+1} - eps_f grad p - div(F u) + visc)`,
/// `R = eps^{n+1}_f rho`, `M = (eps rho)^n_f`; convection and viscous terms are in flux form and
/// telescope to zero over a periodic box, so `sum V (R u^{n+1} - M u^n + dt eps_f grad p)` is
/// the drag impulse.
fn gas_drag_impulse(gas: &GasSolver, before: &GasState, eps_new: &[f64], dt: f64) -> [f64; 3] {
    let g = *gas.grid();
    let lay = *gas.layout();
    let p = gas.pressure();
    let vol = g.cell_volume();
    let h = g.dx();
    let mut out = [0.0; 3];
    for c in 0..g.cells() {
        let (i, j, k) = g.ijk(c);
        for a in 0..3 {
            let mut q = [i, j, k];
            q[a] = (q[a] + 1) % g.n[a];
            let r = g.index(q[0], q[1], q[2]);
            let eps_f = 0.5 * (eps_new[c] + eps_new[r]);
            let m_f = 0.5 * (before.mass[lay.padded(c)] + before.mass[lay.padded(r)]);
            let face = lay.idx(i + 1, j + 1, k + 1);
            let u_new = gas.state().u[a][face];
            let u_old = before.u[a][face];
            out[a] += vol * (eps_f * RHO * u_new - m_f * u_old + dt * eps_f * (p[r] - p[c]) / h[a]);
        }
    }
    out
}

/// A 4 x 3 x 5 periodic box (1 cm cells) with a cubic lattice of glass spheres, 3 mm in
/// x < 2 cm (eps 0.62) and 1 mm beyond (eps 0.99), all moving at random velocities: both drag
/// branches. Air, constant density, no gravity, Scene B's fluid and DEM steps; the particles
/// never touch (gaps >= 0.17 mm, motion < 8 um per step).
///
/// 3a. At one state, the drag the DEM's force pass applies, summed over the particles, equals
///     -sum_c V_c (alpha_c - beta_c u_c) of the fields the DEM gives the gas, u_c the gas
///     velocity it was given: the mapping's weights sum to one and both use the same frozen
///     drag factors and slip, so round-off (relative 1e-12 of sum_c V beta |u|).
/// 3b. The gas solver's step removes exactly dt sum_c V (beta_c u^{n+1}_c - alpha_c) with the
///     cell-centred u^{n+1} (the face averages of beta and alpha telescope onto the cells in a
///     periodic box): to round-off of the momentum sums (1e-12 of the drag impulse plus a few
///     ulp of the gas momentum per face); the gas solves' residuals were measured not to
///     enter (tolerance 1e-10 and 1e-12 give the same sums). See the note in the test on y, z.
/// 3c. Over a DEM-first macro step the particles gain sum_k dt_DEM F(t_k) with u^n, the gas
///     loses dt F computed from v^{n+1} and u^{n+1}: the explicit lag of the coupling. Per
///     particle the difference is at most h (|F(t_0) - F_gas| + |F(t_N) - F(t_0)|) when the
///     force changes monotonically over the step; that bound, from the measured forces, is
///     asserted and the lag reported.
#[test]
fn drag_momentum_balances_between_gas_and_particles() {
    // Min-mod TVD momentum convection (the scene default). Until 2026-12-23 it was not
    // conservative across a periodic seam (the far-upwind value was taken on one side of the
    // seam only, which put 2.3e-5 of the drag impulse into this balance, and this test ran
    // with upwind); crates/gas/src/solver/momentum.rs now takes the far node's periodic image.
    let conv = "tvd";
    let size = [0.04, 0.03, 0.05];
    let cells = [4, 3, 5];
    let grid = Grid::new(cells, size);
    let vc = grid.cell_volume();
    // A cubic lattice of three sites per cell along every axis (spacing 3.33 mm): commensurate
    // with the grid, so with the wall mirror the mapped porosity is uniform along y and z and
    // varies along x only (see 3b); 3 mm spheres in x < 2 cm, 1 mm spheres beyond.
    let sp = 0.01 / 3.0;
    let mut rng = hotbed::dem::bed::Rng(11);
    let mut p = Particles::default();
    for k in 0..15 {
        for j in 0..9 {
            for i in 0..12 {
                let d = if i < 6 { 0.003 } else { 0.001 };
                let x: [f64; 3] = std::array::from_fn(|a| ([i, j, k][a] as f64 + 0.5) * sp);
                p.push(x, d, RHO_P, 300.0, false);
                let n = p.len() - 1;
                p.v[n] = std::array::from_fn(|_| 0.3 * (2.0 * rng.uniform() - 1.0));
            }
        }
    }
    let h = 2.5e-5;
    let mut dem = DemSolver::with_params(
        dem_params(size, h / 10.0),
        p,
        Kernel::new(grid, 1.0).unwrap(),
    )
    .unwrap();
    let sc = scene(&format!(
        r#"
[time]
t_end = 1
dt_fluid = {h}
dem_substeps = 10
[domain]
lx = {}
ly = {}
lz = {}
cells = [{}, {}, {}]
[gas]
model = "constant_density"
density = {RHO}
viscosity = {MU}
conductivity = {K_F}
cp = {CP}
temperature = 300
pressure = {P0}
energy = false
gravity = [0, 0, 0]
tolerance = 1e-10
initial_velocity = [0.2, -0.1, 1.45]
convection = "{conv}"
[gas.boundaries]
x_min = {{ kind = "periodic" }}
x_max = {{ kind = "periodic" }}
y_min = {{ kind = "periodic" }}
y_max = {{ kind = "periodic" }}
z_min = {{ kind = "periodic" }}
z_max = {{ kind = "periodic" }}
"#,
        size[0], size[1], size[2], cells[0], cells[1], cells[2]
    ));
    let mut gas = GasSolver::new(&sc).unwrap();
    // The DEM sees the gas with a uniform pressure: the pressure force is then exactly zero
    // and the force pass's total is the drag alone (gravity 0, no contacts).
    let for_dem = |gas: &GasSolver| {
        let mut g = gas_fields(gas);
        g.p.iter_mut().for_each(|p| *p = P0);
        g
    };
    // Two gas steps with the DEM's fields (the particles not yet moved, so the porosity still
    // varies along x only, see 3b): a non-uniform gas flow.
    for _ in 0..2 {
        let g = for_dem(&gas);
        let f = dem.coupling_fields(&g, h);
        gas.set_coupling(&f).unwrap();
        gas.step(h).unwrap();
    }
    let drag = DragModel::ErgunWenYu(ErgunWenYu);
    // ---- 3a: one state, force pass against the fields.
    let g0 = for_dem(&gas);
    let f0 = dem.coupling_fields(&g0, h);
    let at0 = dem.gas_at_particles(&g0).clone();
    let (lo, hi) = at0
        .eps
        .iter()
        .fold((1.0f64, 0.0f64), |(l, u), e| (l.min(*e), u.max(*e)));
    assert!(
        lo < 0.8 && hi > 0.8,
        "both drag branches: eps in [{lo}, {hi}]"
    );
    dem.compute_forces().unwrap();
    assert_eq!(dem.max_overlap_ratio, 0.0, "particles touch");
    let ids0 = dem.particles.id.clone();
    let force0: Vec<[f64; 3]> = dem.particles.force.clone();
    let mut sum_f = [0.0; 3];
    for fi in &force0 {
        for a in 0..3 {
            sum_f[a] += fi[a];
        }
    }
    let scale: f64 = (0..grid.cells())
        .map(|c| vc * f0.beta[c] * norm([g0.u[0][c], g0.u[1][c], g0.u[2][c]]))
        .sum();
    for a in 0..3 {
        let grid_side: f64 = (0..grid.cells())
            .map(|c| vc * (f0.alpha[a][c] - f0.beta[c] * g0.u[a][c]))
            .sum();
        println!(
            "3a axis {a}: particles' drag {:.12e} N, gas sink -sum V (alpha - beta u) {:.12e} N, \
             rel {:.1e}",
            sum_f[a],
            -grid_side,
            (sum_f[a] + grid_side).abs() / scale
        );
        assert!((sum_f[a] + grid_side).abs() <= 1e-12 * scale);
    }
    // ---- 3b: the gas solver's step with these fields removes their cell sum.
    let start = gas.state().clone();
    gas.set_coupling(&f0).unwrap();
    gas.step(h).unwrap();
    let g1 = gas_fields(&gas);
    let j_g = gas_drag_impulse(&gas, &start, &f0.porosity, h);
    let drag_scale: f64 = h
        * (0..grid.cells())
            .map(|c| vc * f0.beta[c] * norm([g1.u[0][c], g1.u[1][c], g1.u[2][c]]))
            .sum::<f64>();
    // Round-off of the momentum sums, whose terms (the gas momentum per face, ~1e-7 N s) are
    // far larger than the drag impulse they differ by: a few ulp of each term, summed.
    let mom_scale: f64 = (0..3)
        .map(|a| {
            (0..grid.cells())
                .map(|c| {
                    let face = start.u[a].len().min(gas.layout().padded(c));
                    vc * RHO * (start.u[a][face].abs() + gas.state().u[a][face].abs())
                })
                .sum::<f64>()
        })
        .fold(0.0, f64::max);
    for a in 0..3 {
        let cell_sum: f64 = h
            * (0..grid.cells())
                .map(|c| vc * (f0.alpha[a][c] - f0.beta[c] * g1.u[a][c]))
                .sum::<f64>();
        // x: round-off. y, z: the gas solver's viscous operator is not conservative across a
        // periodic seam where the porosity varies along another axis (a control run with no
        // drag at all: momentum changes by 8e-15 N s with a 3-D porosity field, exactly 0 with
        // mu -> 0 or a porosity varying along one axis only, and then for the components
        // normal to that axis): that leak, 1.2e-9 of the drag impulse here, is allowed on y and
        // z (not on x, where it is absent) and reported; it is not a drag-coupling term.
        let leak = if a == 0 { 0.0 } else { 1e-8 * drag_scale };
        let tol = 1e-12 * drag_scale + 16.0 * EPS_M * mom_scale + leak;
        println!(
            "3b axis {a}: gas solver's drag impulse {:.12e} N s, h sum V (alpha - beta u^(n+1)) \
             {cell_sum:.12e} N s, rel {:.1e} (tolerance {:.1e})",
            j_g[a],
            (j_g[a] - cell_sum).abs() / drag_scale,
            tol / drag_scale
        );
        assert!(
            (j_g[a] - cell_sum).abs() <= tol,
            "axis {a}: gas step {} vs cells {cell_sum}",
            j_g[a]
        );
    }
    gas.set_state(&start).unwrap();
    // ---- 3c: a DEM-first macro step.
    let mass: Vec<f64> = dem.particles.mass.clone();
    let v_before: Vec<[f64; 3]> = dem.particles.v.clone();
    dem.advance(h, Some(&g0)).unwrap();
    let idx = dem.index_of_id();
    let mut j_p = [0.0; 3];
    for (k, &id) in ids0.iter().enumerate() {
        let i = idx[id as usize];
        for a in 0..3 {
            j_p[a] += mass[k] * (dem.particles.v[i][a] - v_before[k][a]);
        }
    }
    let f1 = dem.coupling_fields(&g0, h);
    // The forces at the end of the step (x^{n+1}, v^{n+1}, u^n) and the gas's view of each
    // particle's drag (B from the slip to u^n, times u^{n+1} - v^{n+1}).
    let at1 = dem.gas_at_particles(&g0).clone();
    dem.compute_forces().unwrap();
    let force_end = dem.particles.force.clone();
    let v_end = dem.particles.v.clone();
    let b_gas: Vec<f64> = (0..dem.len())
        .map(|i| {
            let slip = norm(std::array::from_fn(|a| at1.u[i][a] - v_end[i][a]));
            PI / 6.0
                * dem.particles.diameter[i].powi(3)
                * drag.frozen_beta_per_solid(&at1.drag[i], slip)
        })
        .collect();
    let before = gas.state().clone();
    gas.set_coupling(&f1).unwrap();
    gas.step(h).unwrap();
    let g1 = gas_fields(&gas);
    let j_g = gas_drag_impulse(&gas, &before, &f1.porosity, h);
    let at2 = dem.gas_at_particles(&g1).clone();
    let mut bound = [0.0; 3];
    for (k, &id) in ids0.iter().enumerate() {
        let i = idx[id as usize];
        for a in 0..3 {
            let f_gas = b_gas[i] * (at2.u[i][a] - v_end[i][a]);
            bound[a] += h * ((force0[k][a] - f_gas).abs() + (force_end[i][a] - force0[k][a]).abs());
        }
    }
    for a in 0..3 {
        let lag = (j_p[a] + j_g[a]).abs();
        println!(
            "3c axis {a}: particles gained {:.9e} N s, gas lost {:.9e} N s over the macro step: \
             lag {:.2e} N s = {:.2e} of it (monotone bound {:.2e} N s)",
            j_p[a],
            -j_g[a],
            lag,
            lag / j_p[a].abs(),
            bound[a]
        );
        assert!(
            lag <= bound[a],
            "axis {a}: lag {lag} above the bound {}",
            bound[a]
        );
    }
}
