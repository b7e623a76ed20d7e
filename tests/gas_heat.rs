//! Gas solver, energy verification: sine-mode heat diffusion (with observed order), TVD
//! advection of a temperature step, conservation of mass and enthalpy in a closed box, and the
//! ideal-gas pressure rise of a heated closed box.

mod gas_common;
use gas_common::scene;
use hotbed::gas::{DemFields, GasSolver};

fn closed_box(model: &str, cells: [usize; 3], size: [f64; 3], extra: &str) -> GasSolver {
    let sc = scene(&format!(
        r#"
[time]
t_end = 1
dt_fluid = 1e-3
dem_substeps = 1
[domain]
lx = {}
ly = {}
lz = {}
cells = [{}, {}, {}]
[gas]
model = "{model}"
{extra}
[gas.boundaries]
x_min = {{ kind = "no_slip" }}
x_max = {{ kind = "no_slip" }}
y_min = {{ kind = "no_slip" }}
y_max = {{ kind = "no_slip" }}
z_min = {{ kind = "no_slip" }}
z_max = {{ kind = "no_slip" }}
"#,
        size[0], size[1], size[2], cells[0], cells[1], cells[2]
    ));
    GasSolver::new(&sc).unwrap()
}

/// Decay rate of the cos(pi x / L) mode in a liquid at rest, porosity 0.5 (so k_eff of Eq. 7
/// matters), against exp(-k_eff/(rho cp) (pi/L)^2 t). Returns the relative rate error.
fn diffusion_rate_error(nx: usize) -> f64 {
    let mut gas = closed_box(
        "constant_density",
        [nx, 1, 1],
        [1.0, 0.1, 0.1],
        "density = 1\nviscosity = 1\nconductivity = 1\ncp = 1\ntemperature = 300\ngravity = [0, 0, 0]\ntolerance = 1e-12",
    );
    let g = *gas.grid();
    let mut c = DemFields::empty(g.cells());
    c.porosity.iter_mut().for_each(|e| *e = 0.5);
    gas.set_coupling(&c).unwrap();
    let h = 1.0 / nx as f64;
    let lay = *gas.layout();
    let mut st = gas.state().clone();
    for i in 0..nx {
        let x = (i as f64 + 0.5) * h;
        st.t[lay.idx(i + 1, 1, 1)] = 300.0 + 10.0 * (std::f64::consts::PI * x).cos();
    }
    gas.set_state(&st).unwrap();
    let amp = |gas: &GasSolver| {
        let t = gas.temperature();
        let (mut num, mut den) = (0.0, 0.0);
        for (i, ti) in t.iter().enumerate() {
            let m = (std::f64::consts::PI * (i as f64 + 0.5) * h).cos();
            num += (ti - 300.0) * m;
            den += m * m;
        }
        num / den
    };
    let a0 = amp(&gas);
    // dt proportional to h^2 so that time (O(dt)) and space (O(h^2)) errors shrink alike
    let dt = 0.2 * h * h;
    let steps = (0.1 / dt).round() as usize;
    for _ in 0..steps {
        gas.step(dt).unwrap();
    }
    let t_end = steps as f64 * dt;
    let rate = -(amp(&gas) / a0).ln() / t_end;
    let eps: f64 = 0.5;
    let k_eff = (1.0 - (1.0 - eps).sqrt()) / eps;
    let exact = k_eff / 1.0 * std::f64::consts::PI.powi(2);
    (rate - exact).abs() / exact
}

#[test]
fn sine_mode_decay_and_order() {
    let mut errs = Vec::new();
    for nx in [8, 16, 32] {
        let e = diffusion_rate_error(nx);
        let h = 1.0 / nx as f64;
        println!("diffusion nx = {nx}: relative decay-rate error {e:.3e}");
        // Leading errors: space (pi h)^2/12 = 0.82 h^2, implicit Euler dt*lambda/2 = 0.58 h^2.
        assert!(e < 1.5 * h * h, "nx = {nx}: rate error {e} > 1.5 h^2");
        errs.push(e);
    }
    for w in errs.windows(2) {
        let order = (w[0] / w[1]).log2();
        println!("diffusion observed order: {order:.3}");
        assert!(order > 1.8, "observed order {order}");
    }
}

#[test]
fn temperature_step_is_tvd_and_in_place() {
    let nx = 100;
    let sc = scene(&format!(
        r#"
[time]
t_end = 1
dt_fluid = 2.5e-3
dem_substeps = 1
[domain]
lx = 1
ly = 0.01
lz = 0.01
cells = [{nx}, 1, 1]
[gas]
model = "constant_density"
density = 1
viscosity = 1e-9
conductivity = 1e-12
cp = 1
temperature = 300
gravity = [0, 0, 0]
initial_velocity = [1, 0, 0]
[gas.boundaries]
x_min = {{ kind = "inflow", velocity = [1, 0, 0], temperature = 400 }}
x_max = {{ kind = "pressure_outlet" }}
y_min = {{ kind = "periodic" }}
y_max = {{ kind = "periodic" }}
z_min = {{ kind = "periodic" }}
z_max = {{ kind = "periodic" }}
"#
    ));
    let mut gas = GasSolver::new(&sc).unwrap();
    let dt = 2.5e-3; // CFL 0.25
    let steps = 200;
    for n in 0..steps {
        gas.step(dt).unwrap();
        let t = gas.temperature();
        // TVD: no value outside the initial/inflow range (round-off slack)
        for (i, ti) in t.iter().enumerate() {
            assert!(
                *ti >= 300.0 - 1e-9 && *ti <= 400.0 + 1e-9,
                "step {n}, cell {i}: T = {ti}"
            );
        }
    }
    let t = gas.temperature();
    let h = 1.0 / nx as f64;
    let i = (0..nx - 1)
        .find(|&i| t[i] >= 350.0 && t[i + 1] < 350.0)
        .expect("a front");
    let x_mid = (i as f64 + 0.5) * h + (t[i] - 350.0) / (t[i] - t[i + 1]) * h;
    // energy uses the mass fluxes of the previous step: the first step carries none
    let x_exact = 1.0 * (steps - 1) as f64 * dt;
    println!("front at {x_mid:.4} m, expected {x_exact:.4} m (h = {h})");
    // min-mod smears the step over a few cells symmetrically; the mid value stays within a cell
    assert!(
        (x_mid - x_exact).abs() < h,
        "front at {x_mid}, expected {x_exact}"
    );
}

#[test]
fn closed_box_conserves_mass_and_enthalpy() {
    let mut gas = closed_box(
        "ideal_gas",
        [8, 2, 8],
        [0.08, 0.02, 0.08],
        "viscosity = 1.8e-5\nconductivity = 0.026\ncp = 1010\ntemperature = 300\ntolerance = 1e-10",
    );
    let g = *gas.grid();
    let mut c = DemFields::empty(g.cells());
    for cell in 0..g.cells() {
        let (i, _, k) = g.ijk(cell);
        let x = (i as f64 + 0.5) / 8.0;
        let z = (k as f64 + 0.5) / 8.0;
        c.porosity[cell] = 0.7 + 0.25 * (6.0 * x).sin() * (4.0 * z).cos();
        c.beta[cell] = 200.0 * (1.0 - c.porosity[cell]);
        c.heat_source[cell] = if i < 3 && k < 3 { 2e6 } else { 0.0 };
        c.heat_coeff[cell] = if i > 4 { 500.0 } else { 0.0 };
        c.heat_source[cell] += c.heat_coeff[cell] * 310.0;
    }
    gas.set_coupling(&c).unwrap();
    let dt = 1e-3;
    gas.step(dt).unwrap();
    let m0 = gas.total_mass();
    let h0 = gas.total_enthalpy();
    let mut q = 0.0;
    for _ in 0..200 {
        gas.step(dt).unwrap();
        q += gas.interphase_heat_rate() * dt;
    }
    let m1 = gas.total_mass();
    let h1 = gas.total_enthalpy();
    println!(
        "mass {m0:.15e} -> {m1:.15e}; enthalpy rise {:.9e} J, heat added {q:.9e} J",
        h1 - h0
    );
    // continuity is applied in flux form: the fluxes cancel pairwise, only round-off remains
    assert!((m1 - m0).abs() <= 1e-13 * m0, "mass {m0} -> {m1}");
    // enthalpy: the energy equation is solved to a relative residual 1e-12 of ||b|| (b ~ mass cp
    // T / dt); summed over 128 cells that bounds the balance error by ~1e-7 of the heat added.
    assert!(
        ((h1 - h0) - q).abs() <= 1e-6 * q.abs(),
        "enthalpy rise {} vs heat {q}",
        h1 - h0
    );
    let umax = (0..3)
        .flat_map(|a| gas.velocity(a))
        .fold(0.0f64, |m, v| m.max(v.abs()));
    assert!(
        umax > 1e-6,
        "the non-uniform heating must drive a flow (|u| = {umax})"
    );
}

#[test]
fn heated_box_follows_gas_law() {
    let (t0, p0, cp, hs) = (300.0, 101_325.0, 1010.0, 2e5);
    let mut gas = closed_box(
        "ideal_gas",
        [4, 1, 4],
        [0.04, 0.01, 0.04],
        "viscosity = 1.8e-5\nconductivity = 0.026\ncp = 1010\ntemperature = 300\ngravity = [0, 0, 0]\ntolerance = 1e-12",
    );
    let g = *gas.grid();
    let mut c = DemFields::empty(g.cells());
    c.heat_source.iter_mut().for_each(|q| *q = hs);
    gas.set_coupling(&c).unwrap();
    let rho0 = p0 * 0.02896 / (hotbed::gas::R_GAS * t0);
    let dt = 1e-3;
    for _ in 0..500 {
        gas.step(dt).unwrap();
    }
    let t_exact = t0 + hs * 0.5 / (rho0 * cp);
    let (t, p) = (gas.temperature(), gas.pressure());
    for cell in 0..g.cells() {
        // uniform heating at constant volume: rho stays rho0; the energy update is exact for a
        // constant source, so only solver tolerances (1e-12 relative) remain
        assert!(
            (t[cell] - t_exact).abs() < 1e-8 * t_exact,
            "T {} vs {t_exact}",
            t[cell]
        );
        let p_law = p0 * t[cell] / t0;
        assert!(
            (p[cell] - p_law).abs() < 1e-8 * p_law,
            "p {} vs gas law {p_law}",
            p[cell]
        );
    }
    println!(
        "heated box: T {t0} -> {:.4} K, p {p0} -> {:.2} Pa (gas law {:.2})",
        t[0],
        p[0],
        p0 * t[0] / t0
    );
}
