//! Gas solver, flow verification: plane Poiseuille flow (with observed order), Ergun pressure
//! drop through a fixed porosity field, and stability of the implicit drag.

#![allow(clippy::needless_range_loop)]
mod gas_common;
use gas_common::{ergun_beta, scene};
use hotbed::gas::{DemFields, GasSolver};

/// Plane Poiseuille flow: periodic in x, walls at z = 0 and H, driven by a body force g_x.
/// Returns the largest velocity error relative to u_max after reaching the steady state.
fn poiseuille(nz: usize) -> (f64, f64) {
    let (h, mu, rho, g): (f64, f64, f64, f64) = (1.0, 0.1, 1.0, 1.0);
    let sc = scene(&format!(
        r#"
[time]
t_end = 1
dt_fluid = 10
dem_substeps = 1
[domain]
lx = 0.25
ly = 0.25
lz = {h}
cells = [2, 1, {nz}]
[gas]
model = "constant_density"
density = {rho}
viscosity = {mu}
conductivity = 1
cp = 1
temperature = 300
energy = false
gravity = [{g}, 0, 0]
tolerance = 1e-10
[gas.boundaries]
x_min = {{ kind = "periodic" }}
x_max = {{ kind = "periodic" }}
y_min = {{ kind = "periodic" }}
y_max = {{ kind = "periodic" }}
z_min = {{ kind = "no_slip" }}
z_max = {{ kind = "no_slip" }}
"#
    ));
    let mut gas = GasSolver::new(&sc).unwrap();
    // dt = 10 s is 10 viscous times: implicit Euler damps the slowest mode by ~11 per step.
    for _ in 0..25 {
        gas.step(10.0).unwrap();
    }
    let c = rho * g / (2.0 * mu);
    let umax = c * h * h / 4.0;
    let dz = h / nz as f64;
    let mut err: f64 = 0.0;
    let mut q = 0.0;
    for k in 0..nz {
        let z = (k as f64 + 0.5) * dz;
        let u = gas.face_velocity(0, [0, 0, k as isize]);
        err = err.max((u - c * z * (h - z)).abs() / umax);
        q += u * dz;
    }
    let q_exact = rho * g * h.powi(3) / (12.0 * mu);
    (err, (q - q_exact).abs() / q_exact)
}

#[test]
fn poiseuille_profile_and_order() {
    let mut errs = Vec::new();
    for nz in [8, 16, 32] {
        let (e, eq) = poiseuille(nz);
        let h = 1.0 / nz as f64;
        println!(
            "Poiseuille nz = {nz}: max velocity error / u_max = {e:.3e}, flow-rate error {eq:.3e}"
        );
        // The wall ghost phi_b = -phi_1 is second order: for the quadratic profile the discrete
        // solution is the exact one shifted by c h^2 / 4, i.e. (h/H)^2 of u_max. 10 % slack.
        assert!(
            e <= 1.1 * h * h,
            "nz = {nz}: error {e} > (h/H)^2 = {}",
            h * h
        );
        assert!(eq <= 3.5 * h * h, "nz = {nz}: flow-rate error {eq}");
        errs.push(e);
    }
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        println!("Poiseuille observed order: {order:.3}");
        assert!(
            order > 1.8,
            "observed order {order} (second-order scheme expected)"
        );
    }
}

/// Column with inflow at the bottom and a pressure outlet at the top, porosity 0.4 in the
/// lower half and 0.5 in the upper half, beta from the Ergun law for the interstitial velocity.
fn column(
    model: &str,
    u0: f64,
    nz: usize,
    lz: f64,
    dt: f64,
    beta_of: impl Fn(f64, f64) -> f64,
) -> (GasSolver, Vec<f64>) {
    let sc = scene(&format!(
        r#"
[time]
t_end = 1
dt_fluid = {dt}
dem_substeps = 1
[domain]
lx = 0.02
ly = 0.02
lz = {lz}
cells = [2, 1, {nz}]
[gas]
model = "{model}"
density = 1.2
viscosity = 1.8e-5
conductivity = 0.026
cp = 1010
temperature = 300
energy = false
gravity = [0, 0, 0]
tolerance = 1e-10
initial_velocity = [0, 0, {u0}]
[gas.boundaries]
x_min = {{ kind = "free_slip" }}
x_max = {{ kind = "free_slip" }}
y_min = {{ kind = "free_slip" }}
y_max = {{ kind = "free_slip" }}
z_min = {{ kind = "inflow", velocity = [0, 0, {u0}], temperature = 300 }}
z_max = {{ kind = "pressure_outlet" }}
"#
    ));
    let gas = GasSolver::new(&sc).unwrap();
    let g = *gas.grid();
    let mut c = DemFields::empty(g.cells());
    let mut eps = vec![0.0; g.cells()];
    for cell in 0..g.cells() {
        let (_, _, k) = g.ijk(cell);
        eps[cell] = if k < nz / 2 { 0.4 } else { 0.5 };
        c.porosity[cell] = eps[cell];
        c.beta[cell] = beta_of(eps[cell], u0 / eps[cell]);
    }
    let mut gas = gas;
    gas.set_coupling(&c).unwrap();
    (gas, eps)
}

#[test]
fn ergun_pressure_drop() {
    let (mu, rho, d, u0) = (1.8e-5, 1.2, 0.002, 0.5);
    let nz = 40;
    let lz = 0.4;
    let (mut gas, _) = column("constant_density", u0, nz, lz, 1e-3, |e, u| {
        ergun_beta(e, mu, rho, d, u)
    });
    for _ in 0..50 {
        gas.step(1e-3).unwrap();
    }
    let p = gas.pressure();
    let g = *gas.grid();
    let dz = lz / nz as f64;
    for (eps, k1, k2) in [(0.4f64, 3, 16), (0.5f64, 23, 36)] {
        let dpdz = (p[g.index(0, 0, k1)] - p[g.index(0, 0, k2)]) / ((k2 - k1) as f64 * dz);
        let ergun = 150.0 * (1.0 - eps).powi(2) * mu * u0 / (eps.powi(3) * d * d)
            + 1.75 * (1.0 - eps) * rho * u0 * u0 / (eps.powi(3) * d);
        println!("eps = {eps}: -dp/dz = {dpdz:.6} Pa/m, Ergun {ergun:.6} Pa/m");
        // In the uniform part of each layer the discrete steady balance is beta u = -eps dp/dz
        // exactly; what remains is the solver tolerance (1e-10) and round-off.
        assert!(
            (dpdz - ergun).abs() <= 1e-6 * ergun,
            "eps {eps}: {dpdz} vs {ergun}"
        );
        let w = gas.face_velocity(2, [0, 0, (k1 + 2) as isize]);
        // continuity fixes u = U/eps up to the pressure-solve residual (1e-12 of p ~ 1e5 Pa)
        assert!(
            (w - u0 / eps).abs() < 1e-8 * u0,
            "interstitial {w} vs {}",
            u0 / eps
        );
    }
}

/// Semi-implicit drag: beta dt / (eps rho) = 1e4 in a compressible gas column stays stable
/// and relaxes to the steady state (constant mass flux, local Darcy balance).
#[test]
fn stiff_drag_is_stable() {
    let dt = 1e-3;
    let u0 = 0.01;
    let (mut gas, _) = column("ideal_gas", u0, 20, 0.05, dt, |e, _| 1e4 * e * 1.2 / dt);
    for _ in 0..1500 {
        gas.step(dt).unwrap();
    }
    let g = *gas.grid();
    let st = gas.state();
    let lay = *gas.layout();
    let flux_in = st.flux[2][lay.idx(1, 1, 0)];
    let p = gas.pressure();
    let dz = 0.05 / 20.0;
    for k in 1..g.n[2] - 1 {
        let f = st.flux[2][lay.idx(1, 1, k + 1)];
        // steady state: the mass flux is the same on every face. The pressure relaxes by
        // diffusion with D = p eps / beta ~ 8e-3 m2/s; slowest mode 4 L^2/(pi^2 D) ~ 0.12 s,
        // so 1.5 s leaves ~e^-12 of the start-up transient, far below the 1e-3 asserted.
        assert!(
            (f - flux_in).abs() < 1e-3 * flux_in,
            "k = {k}: flux {f} vs {flux_in}"
        );
        if k == g.n[2] / 2 {
            continue; // porosity interface
        }
        let (e, beta) = if k < g.n[2] / 2 {
            (0.4, 1e4 * 0.4 * 1.2 / dt)
        } else {
            (0.5, 1e4 * 0.5 * 1.2 / dt)
        };
        let w = gas.face_velocity(2, [0, 0, k as isize]);
        let dpdz = (p[g.index(0, 0, k + 1)] - p[g.index(0, 0, k)]) / dz;
        assert!(
            (e * dpdz + beta * w).abs() < 1e-3 * beta * w,
            "k = {k}: Darcy balance {} vs {}",
            -e * dpdz,
            beta * w
        );
    }
    println!("stiff drag: beta dt/(eps rho) = 1e4, inflow flux {flux_in:.6e} kg/(m2 s), stable");
}
