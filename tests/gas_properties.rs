//! Temperature-dependent gas properties (`gas.properties`): Sutherland's law against its
//! formula and air tables, the default's bits, the law at work in the DEM's drag and heat
//! transfer and in the gas's viscous stresses and conduction, the scene key, the bed key.

mod common;
mod gas_common;

use hotbed::dem::contact::ContactModel;
use hotbed::dem::drag::{DragModel, ErgunWenYu};
use hotbed::dem::linear_spring::LinearSpringDashpot;
use hotbed::dem::{DemParams, DemSolver, GasFields, Kernel, Particles};
use hotbed::gas::{DemFields, GasSolver};
use hotbed::grid::Grid;
use hotbed::properties::{sutherland, GasProperties, PropertyLaw};
use hotbed::run::{run_scene, RunOptions};
use hotbed::scene::{Integrator, Scene};

/// FNV-1a 64 over the bits of every value.
fn fnv(values: impl IntoIterator<Item = f64>) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for v in values {
        for b in v.to_bits().to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    }
    h
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

// ---------------------------------------------------------------------------------------------
// The law

/// Sutherland's law anchored at the scene's 300 K air (1.8e-5 Pa s, 0.026 W/(m K)) against the
/// formula written out, and against air at 1 atm (Incropera & DeWitt, Fundamentals of Heat and
/// Mass Transfer, Table A.4: mu = 184.6, 305.8, 398.1 e-7 Pa s and k = 26.3, 46.9, 62.0 e-3
/// W/(m K) at 300, 600, 900 K). The law's ratio to 300 K within 2.5 % of the table's (measured:
/// mu -1.4 % at 600 K, -2.1 % at 900 K; k -1.3 %, -0.5 %); anchored at the table's own 300 K
/// values, the law's values within 2.5 % of the table's (mu(900 K) = 3.896e-5 against 3.981e-5,
/// k(900 K) = 0.06171 against 0.0620). At the anchor the law gives the scene's values exactly.
#[test]
fn sutherland_against_formula_and_air_tables() {
    let scene = GasProperties::Sutherland {
        mu_ref: 1.8e-5,
        k_ref: 0.026,
        t_ref: 300.0,
    };
    assert_eq!(scene.viscosity(300.0), 1.8e-5);
    assert_eq!(scene.conductivity(300.0), 0.026);
    let table = [
        (300.0, 184.6e-7, 26.3e-3),
        (600.0, 305.8e-7, 46.9e-3),
        (900.0, 398.1e-7, 62.0e-3),
    ];
    let tabulated = GasProperties::Sutherland {
        mu_ref: table[0].1,
        k_ref: table[0].2,
        t_ref: 300.0,
    };
    for (t, mu_tab, k_tab) in table {
        let formula = |x_ref: f64, s: f64| x_ref * (t / 300.0f64).powf(1.5) * (300.0 + s) / (t + s);
        let (mu, k) = (scene.viscosity(t), scene.conductivity(t));
        assert!(rel(mu, formula(1.8e-5, 110.4)) < 1e-14, "mu({t})");
        assert!(rel(k, formula(0.026, 194.0)) < 1e-14, "k({t})");
        assert!(rel(sutherland(t, 300.0, 110.4), mu / 1.8e-5) < 1e-14);
        let (mu_r, k_r) = (mu / 1.8e-5, k / 0.026);
        let (mu_rt, k_rt) = (mu_tab / table[0].1, k_tab / table[0].2);
        let (mu_a, k_a) = (tabulated.viscosity(t), tabulated.conductivity(t));
        println!(
            "T = {t} K: scene-anchored mu = {mu:.4e} Pa s, k = {k:.5} W/(m K); ratios to 300 K \
             mu {mu_r:.4} (table {mu_rt:.4}, {:+.2} %), k {k_r:.4} (table {k_rt:.4}, {:+.2} %); \
             table-anchored mu = {mu_a:.4e} ({:+.2} %), k = {k_a:.5} ({:+.2} %)",
            100.0 * (mu_r / mu_rt - 1.0),
            100.0 * (k_r / k_rt - 1.0),
            100.0 * (mu_a / mu_tab - 1.0),
            100.0 * (k_a / k_tab - 1.0),
        );
        assert!(
            rel(mu_r, mu_rt) < 0.025 && rel(k_r, k_rt) < 0.025,
            "T = {t}"
        );
        assert!(
            rel(mu_a, mu_tab) < 0.025 && rel(k_a, k_tab) < 0.025,
            "T = {t}"
        );
    }
    // Constant: the same values everywhere.
    let c = PropertyLaw::Constant.anchored(1.8e-5, 0.026, 300.0);
    assert_eq!((c.viscosity(900.0), c.conductivity(900.0)), (1.8e-5, 0.026));
}

// ---------------------------------------------------------------------------------------------
// The default's bits

/// The tiny scene with a lattice bed (no settling) and `extra` lines under `[gas]`.
fn tiny_lattice(extra: &str) -> Scene {
    let text = std::fs::read_to_string(
        std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/tiny.toml"),
    )
    .unwrap();
    let from =
        "bed = { kind = \"fill\", height = \"0.012 m\", seed = 3, settle_time = \"0.04 s\" }";
    let lattice = "bed = { kind = \"cubic_lattice\", count = [8, 3, 5], spacing = 0.0024, origin = [0.0004, 0.0004, 0.0004] }";
    let v0 = "initial_velocity = [0.0, 0.0, 1.1]";
    assert!(text.contains(from) && text.contains(v0));
    let text = text
        .replace(from, lattice)
        .replace(v0, &format!("{v0}\n{extra}"));
    Scene::from_toml(&text, "tiny_lattice").unwrap()
}

/// 40 in-process macro steps (1 ms) of the 700 K jet into the lattice bed, through both units:
/// the hash of every recorded value and of the last exchanged fields, and the hottest gas.
fn run_hash(scene: &Scene, tag: &str) -> (u64, f64) {
    run_hash_via(scene, tag, true)
}

/// [`run_hash`] in process or through the exported FMUs (each reading the scene from its
/// resources).
fn run_hash_via(scene: &Scene, tag: &str, in_process: bool) -> (u64, f64) {
    let tag = format!("{tag}-{}", if in_process { "inprocess" } else { "fmu" });
    let tag = tag.as_str();
    let opts = RunOptions {
        in_process,
        quiet: true,
        no_output: true,
        no_checkpoints: true,
        t_end: Some(1e-3),
        out_dir: Some(
            std::env::temp_dir().join(format!("hotbed-gasprops-{}-{tag}", std::process::id())),
        ),
        ..Default::default()
    };
    let rec = run_scene(scene, &opts).unwrap();
    let last = rec.last.unwrap();
    let mut all: Vec<f64> = rec.rows.iter().flat_map(|r| r.values.clone()).collect();
    for f in [
        &last.porosity,
        &last.t_gas,
        &last.t_solid,
        &last.u_x,
        &last.u_z,
    ] {
        all.extend(f);
    }
    let t_max = last.t_gas.iter().cloned().fold(0.0, f64::max);
    let h = fnv(all);
    println!("{tag}: hash {h:016x}, hottest gas {t_max:.6} K");
    (h, t_max)
}

/// The hash of [`run_hash`] on the lattice scene, computed by the code before `gas.properties`
/// existed (commit 0ba22d2): without the key, and with `properties = "constant"`, a run gives
/// the same bits. The scene's text (the FMUs' GUIDs, the bed keys) leaves the default out.
/// With `sutherland` the run differs (the setting reaches the units) and stays physical.
#[test]
fn constant_default_keeps_the_bits() {
    const BEFORE: u64 = 0x5a62e51c7e24c741;
    let default = tiny_lattice("");
    let constant = tiny_lattice("properties = \"constant\"");
    assert_eq!(default.gas.properties, PropertyLaw::Constant);
    assert!(!default.to_toml().contains("properties"));
    assert_eq!(default.to_toml(), constant.to_toml());
    assert_eq!(run_hash(&default, "default").0, BEFORE);
    assert_eq!(run_hash(&constant, "constant").0, BEFORE);
    let suth = tiny_lattice("properties = \"sutherland\"");
    assert!(suth.to_toml().contains("properties = \"sutherland\""));
    let (h, t_max) = run_hash(&suth, "sutherland");
    assert_ne!(h, BEFORE);
    assert!(t_max > 300.0 && t_max <= 700.0 + 1e-6, "{t_max}");
}

/// Through the exported FMUs (each unit reading `gas.properties` from the scene in its
/// resources) a `sutherland` run gives the in-process run's bits, and the default run the
/// bits of before. Needs the unit libraries (`cargo build --release --workspace`).
#[test]
fn sutherland_reaches_both_fmus() {
    let suth = tiny_lattice("properties = \"sutherland\"");
    assert_eq!(
        run_hash_via(&suth, "sutherland", false).0,
        run_hash_via(&suth, "sutherland", true).0
    );
    assert_eq!(
        run_hash_via(&tiny_lattice(""), "default", false).0,
        0x5a62e51c7e24c741
    );
}

// ---------------------------------------------------------------------------------------------
// The DEM

fn dem_params(size: [f64; 3]) -> DemParams {
    DemParams {
        contact: ContactModel::LinearSpringDashpot(LinearSpringDashpot::new(
            1e4, 3212.7, 0.97, 0.33, 0.1,
        )),
        drag: DragModel::ErgunWenYu(ErgunWenYu),
        integrator: Integrator::Euler,
        dt: 1e-5,
        gravity: [0.0; 3],
        size,
        skin: 0.0003,
        cp: 840.0,
        damping: 0.0,
    }
}

/// One fixed 2 mm particle in a uniform gas at `t_gas` moving at `u` (the particle at rest):
/// (beta/(1-eps) from the frozen drag the next step's forces use, eps at the particle,
/// total beta V/(1-eps) and h_eff A of the coupling fields).
fn dem_at(gas: &GasFields, u: f64) -> (f64, f64, f64, f64) {
    let size = [0.02, 0.02, 0.02];
    let grid = Grid::new([2, 2, 2], size);
    let mut p = Particles::default();
    p.push([0.007, 0.011, 0.009], 0.002, 2526.0, 300.0, true);
    let mut s =
        DemSolver::with_params(dem_params(size), p, Kernel::new(grid, 1.0).unwrap()).unwrap();
    let out = s.coupling_fields(gas, 1e-3);
    let vc = grid.cell_volume();
    let beta_total: f64 = out.beta.iter().sum::<f64>() * vc;
    let h_total: f64 = out.heat_coeff.iter().sum::<f64>() * vc;
    let at = s.gas_at_particles(gas);
    let (frozen, eps) = (at.drag[0], at.eps[0]);
    let drag = DragModel::ErgunWenYu(ErgunWenYu);
    (
        drag.frozen_beta_per_solid(&frozen, u),
        eps,
        beta_total,
        h_total,
    )
}

/// With `sutherland` the DEM evaluates its closures with mu and k_f at the gas temperature
/// interpolated to the particle: in 900 K gas (anchored at 300 K) a particle's drag and heat
/// transfer are, to round-off, those of constant properties mu(900 K), k(900 K), and the
/// Stokes-limit drag (slip 0) is the 300 K one times mu(900 K)/mu(300 K) = 2.1106. At a finite
/// slip beta is the closure's with mu(900 K) (Ergun/Wen-Yu, the eps < 1 of a single particle).
#[test]
fn dem_drag_and_heat_use_the_particle_gas_temperature() {
    let (mu_ref, k_ref, cp, rho) = (1.8e-5, 0.026, 1010.0, 0.39);
    let law = PropertyLaw::Sutherland.anchored(mu_ref, k_ref, 300.0);
    let (mu9, k9) = (law.viscosity(900.0), law.conductivity(900.0));
    let fields = |t: f64, u: f64, mu: f64, k: f64| {
        GasFields::uniform(8, [u, 0.0, 0.0], 1e5, t, rho, mu, k, cp)
    };
    for u in [0.0, 0.05, 1.0, 20.0] {
        let hot = fields(900.0, u, mu_ref, k_ref).with_properties(PropertyLaw::Sutherland, 300.0);
        let same = fields(900.0, u, mu9, k9);
        let cold = fields(900.0, u, mu_ref, k_ref);
        let (b_hot, eps, bt_hot, h_hot) = dem_at(&hot, u);
        let (b_same, _, bt_same, h_same) = dem_at(&same, u);
        let (b_cold, _, _, h_cold) = dem_at(&cold, u);
        let direct = DragModel::ErgunWenYu(ErgunWenYu).beta_per_solid(eps, rho, mu9, u, 0.002);
        println!(
            "slip {u} m/s, eps {eps:.6}: beta/(1-eps) {b_hot:.6e} (mu(900 K) constant \
             {b_same:.6e}, mu(300 K) {b_cold:.6e}, ratio {:.5}); h_eff A {h_hot:.6e} W/K \
             (constant at 900 K {h_same:.6e}, at 300 K {h_cold:.6e})",
            b_hot / b_cold
        );
        assert!(
            rel(b_hot, b_same) < 1e-14 && rel(b_hot, direct) < 1e-13,
            "slip {u}"
        );
        assert!(
            rel(bt_hot, bt_same) < 1e-14,
            "slip {u}: coupling-field beta"
        );
        assert!(rel(h_hot, h_same) < 1e-14, "slip {u}: heat coefficient");
        assert!(h_hot > h_cold, "slip {u}: k(900 K) > k(300 K) must raise h");
        if u == 0.0 {
            // Stokes: beta proportional to mu.
            assert!(rel(b_hot / b_cold, mu9 / mu_ref) < 1e-12);
        }
    }
    // At the anchor temperature the law is the constant one, bit for bit.
    let at_ref = fields(300.0, 1.0, mu_ref, k_ref).with_properties(PropertyLaw::Sutherland, 300.0);
    let constant = fields(300.0, 1.0, mu_ref, k_ref);
    let (a, b) = (dem_at(&at_ref, 1.0), dem_at(&constant, 1.0));
    println!("at 300 K: {a:?} / {b:?}");
    assert!(rel(a.0, b.0) < 1e-15 && rel(a.3, b.3) < 1e-15);
}

// ---------------------------------------------------------------------------------------------
// The gas

fn closed_box(cells: [usize; 3], size: [f64; 3], gas: &str, bounds: &str) -> GasSolver {
    let sc = gas_common::scene(&format!(
        "[time]\nt_end = 1\ndt_fluid = 1e-3\ndem_substeps = 1\n[domain]\nlx = {}\nly = {}\nlz = {}\ncells = [{}, {}, {}]\n[gas]\n{gas}\n[gas.boundaries]\n{bounds}\n",
        size[0], size[1], size[2], cells[0], cells[1], cells[2]
    ));
    GasSolver::new(&sc).unwrap()
}

const WALLS: &str = "x_min = { kind = \"no_slip\" }\nx_max = { kind = \"no_slip\" }\ny_min = { kind = \"no_slip\" }\ny_max = { kind = \"no_slip\" }\nz_min = { kind = \"no_slip\" }\nz_max = { kind = \"no_slip\" }";

/// Decay rate of the cos(pi x / L) temperature mode (amplitude 0.1 K about `t_mean`) in a
/// liquid at rest, porosity 0.5, 16 cells (the heat-diffusion check of tests/gas_heat.rs):
/// (measured rate, exact rate for the conductivity `k_expect`).
fn conduction_rate(properties: &str, k: f64, t_mean: f64, k_expect: f64) -> (f64, f64) {
    let nx = 16;
    let mut gas = closed_box(
        [nx, 1, 1],
        [1.0, 0.1, 0.1],
        &format!("model = \"constant_density\"\ndensity = 1\nviscosity = 1\nconductivity = {k}\n{properties}\ncp = 1\ntemperature = 300\ngravity = [0, 0, 0]\ntolerance = 1e-12"),
        WALLS,
    );
    let g = *gas.grid();
    let mut c = DemFields::empty(g.cells());
    c.porosity.iter_mut().for_each(|e| *e = 0.5);
    gas.set_coupling(&c).unwrap();
    let h = 1.0 / nx as f64;
    let lay = *gas.layout();
    let mut st = gas.state().clone();
    st.t.iter_mut().for_each(|t| *t = t_mean);
    for i in 0..nx {
        let x = (i as f64 + 0.5) * h;
        st.t[lay.idx(i + 1, 1, 1)] = t_mean + 0.1 * (std::f64::consts::PI * x).cos();
    }
    // The ghosts (adiabatic walls: zero gradient) follow their cells.
    st.t[lay.idx(0, 1, 1)] = st.t[lay.idx(1, 1, 1)];
    st.t[lay.idx(nx + 1, 1, 1)] = st.t[lay.idx(nx, 1, 1)];
    gas.set_state(&st).unwrap();
    let amp = |gas: &GasSolver| {
        let t = gas.temperature();
        let (mut num, mut den) = (0.0, 0.0);
        for (i, ti) in t.iter().enumerate() {
            let m = (std::f64::consts::PI * (i as f64 + 0.5) * h).cos();
            num += (ti - t_mean) * m;
            den += m * m;
        }
        num / den
    };
    let a0 = amp(&gas);
    // Time steps of 0.2 h^2 / k, over 0.1 / k s (the same decay as the k = 1 check).
    let dt = 0.2 * h * h / k_expect;
    let steps = (0.1 / (dt * k_expect)).round() as usize;
    for _ in 0..steps {
        gas.step(dt).unwrap();
    }
    let rate = -(amp(&gas) / a0).ln() / (steps as f64 * dt);
    let eps: f64 = 0.5;
    let exact = (1.0 - (1.0 - eps).sqrt()) / eps * k_expect * std::f64::consts::PI.powi(2);
    (rate, exact)
}

/// With `sutherland` the gas conducts with k(T): a mode about a uniform 900 K in a liquid whose
/// conductivity is 1 W/(m K) at its 300 K reference decays at the rate of k(900 K) = 2.3464
/// W/(m K): within 1e-6 of the run with that constant conductivity, and within the check's
/// discretisation error (1.5 h^2 = 5.9e-3 for 16 cells) of the exact rate (measured: 5.45e-3,
/// the constant check's own); about 300 K it decays at the constant rate.
#[test]
fn gas_conduction_uses_k_of_the_temperature() {
    let k9 = sutherland(900.0, 300.0, 194.0);
    let (r_suth, exact) = conduction_rate("properties = \"sutherland\"", 1.0, 900.0, k9);
    let (r_const, _) = conduction_rate("", k9, 900.0, k9);
    let (r_ref, exact_ref) = conduction_rate("", 1.0, 900.0, 1.0);
    println!(
        "k(900 K) = {k9:.5}: decay rate {r_suth:.6} 1/s (constant k(900 K) {r_const:.6}, \
         exact {exact:.6}, error {:.2e}); constant k(300 K): {r_ref:.6} (exact {exact_ref:.6}); \
         ratio {:.5}",
        rel(r_suth, exact),
        r_suth / r_ref
    );
    assert!(rel(r_suth, r_const) < 1e-6);
    assert!(rel(r_suth, exact) < 1.5 / 256.0);
    assert!(rel(r_suth / r_ref, k9) < 1e-6);
    // About the 300 K reference (k within 0.03 % of k_ref over the mode): the constant rate.
    let (a, _) = conduction_rate("properties = \"sutherland\"", 1.0, 300.0, 1.0);
    println!(
        "about 300 K: rate {a:.9} against constant {r_300:.9}",
        r_300 = conduction_rate("", 1.0, 300.0, 1.0).0
    );
    assert!(rel(a, conduction_rate("", 1.0, 300.0, 1.0).0) < 1e-6);
}

/// Plane Poiseuille flow (periodic in x and y, walls at z = 0 and H, body force g_x; the check
/// of tests/gas_flow.rs) in a liquid at a uniform 900 K whose viscosity is 0.1 Pa s at its
/// 300 K reference: with `sutherland` the steady flow rate is rho g H^3 / (12 mu(900 K)), to the
/// discretisation error, and equal to 1e-9 to that of the constant viscosity mu(900 K).
#[test]
fn gas_viscous_stress_uses_mu_of_the_temperature() {
    let poiseuille = |properties: &str, mu: f64| -> f64 {
        let nz = 16;
        let mut gas = closed_box(
            [2, 1, nz],
            [0.25, 0.25, 1.0],
            &format!("model = \"constant_density\"\ndensity = 1\nviscosity = {mu}\nconductivity = 1\n{properties}\ncp = 1\ntemperature = 300\nenergy = false\ngravity = [1, 0, 0]\ntolerance = 1e-10"),
            "x_min = { kind = \"periodic\" }\nx_max = { kind = \"periodic\" }\ny_min = { kind = \"periodic\" }\ny_max = { kind = \"periodic\" }\nz_min = { kind = \"no_slip\" }\nz_max = { kind = \"no_slip\" }",
        );
        let mut st = gas.state().clone();
        st.t.iter_mut().for_each(|t| *t = 900.0);
        gas.set_state(&st).unwrap();
        // dt = 10 s: implicit Euler damps the slowest mode by ~5 per step even at mu(900 K).
        for _ in 0..40 {
            gas.step(10.0).unwrap();
        }
        let dz = 1.0 / nz as f64;
        (0..nz)
            .map(|k| gas.face_velocity(0, [0, 0, k as isize]) * dz)
            .sum()
    };
    let mu9 = 0.1 * sutherland(900.0, 300.0, 110.4);
    let q_suth = poiseuille("properties = \"sutherland\"", 0.1);
    let q_const = poiseuille("", mu9);
    let q_ref = poiseuille("", 0.1);
    let exact = 1.0 / (12.0 * mu9);
    println!(
        "mu(900 K) = {mu9:.5} Pa s: flow rate {q_suth:.6e} m2/s (constant mu(900 K) \
         {q_const:.6e}, exact {exact:.6e}, error {:.2e}); constant mu(300 K) {q_ref:.6e}, \
         ratio {:.5}",
        rel(q_suth, exact),
        q_ref / q_suth
    );
    assert!(rel(q_suth, q_const) < 1e-9);
    assert!(rel(q_suth, exact) < 1e-2);
    assert!(rel(q_ref / q_suth, mu9 / 0.1) < 1e-6);
}

// ---------------------------------------------------------------------------------------------
// The scene

#[test]
fn unknown_law_is_refused_naming_the_key() {
    let text = hotbed::presets::DEFAULT.replacen(
        "conductivity = ",
        "properties = \"ideal\"\nconductivity = ",
        1,
    );
    assert!(text.contains("properties = \"ideal\""));
    let e = Scene::from_toml(&text, "my_scene.toml")
        .expect_err("an unknown law must be refused")
        .to_string();
    println!("{e}");
    assert!(
        e.contains("my_scene.toml")
            && e.contains("gas.properties")
            && e.contains("ideal")
            && e.contains("constant")
            && e.contains("sutherland"),
        "{e}"
    );
    let ok = text.replace("\"ideal\"", "\"sutherland\"");
    let s = Scene::from_toml(&ok, "my_scene.toml").unwrap();
    assert_eq!(s.gas.properties, PropertyLaw::Sutherland);
}

/// The 900 K preset's preparation is at 300 K throughout, where every law is the scene's
/// constant: with `sutherland` it is the same preparation and the same cached bed (key).
/// A preparation that is not at the reference temperature keeps the law.
#[test]
fn isothermal_preparation_keeps_the_bed_key() {
    let preset = hotbed::presets::load("scene_b_d3_t900_f17.55").unwrap();
    let mut suth = preset.clone();
    suth.gas.properties = PropertyLaw::Sutherland;
    let p = preset.preparation.clone().unwrap();
    let key = hotbed::prepare::prepared_key(&preset, &p);
    assert_eq!(key, hotbed::prepare::prepared_key(&suth, &p));
    assert_eq!(
        hotbed::export::bed_key(&preset),
        hotbed::export::bed_key(&suth)
    );
    println!("prepared bed key {key}");
    // The check scene of validation/checks: the preset with only the law, name and output
    // folder changed.
    let check = Scene::load(
        &std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("validation/checks/check_d3_t900_f17.55_sutherland.toml"),
    )
    .unwrap();
    assert_eq!(check.gas.properties, PropertyLaw::Sutherland);
    let cp = check.preparation.clone().unwrap();
    assert_eq!(hotbed::prepare::prepared_key(&check, &cp), key);
    let mut warm = suth.clone();
    warm.particles.temperature = 400.0;
    let ps = hotbed::prepare::preparation_scene(&warm, &p);
    assert_eq!(ps.gas.properties, PropertyLaw::Sutherland);
    assert_ne!(key, hotbed::prepare::prepared_key(&warm, &p));
}

/// The law is not in the DEM unit's serialized state (whose layout stays that of earlier
/// versions): a unit restoring a state takes it from its scene again. A `sutherland` DEM unit
/// in 900 K gas steps to the same heat and drag fields from a deserialized state as from its
/// own, and to other fields than a `constant` unit.
#[test]
fn dem_state_restored_keeps_the_law() {
    use hotbed::master::inprocess::InProcess;
    use hotbed::master::unit::{real_blocks, CoSimUnit};
    let tmp = tempfile::tempdir().unwrap();
    let unit = |scene: &Scene, name: &str| {
        let dir = tmp.path().join(name);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("scene.toml"), scene.to_toml()).unwrap();
        let mut u = InProcess::<hotbed::dem::DemUnit>::new("dem", &dir).unwrap();
        u.setup(0.0, None).unwrap();
        u.enter_init().unwrap();
        u.exit_init().unwrap();
        u
    };
    let h = 2.5e-5;
    let fields = |u: &mut InProcess<hotbed::dem::DemUnit>| -> Vec<f64> {
        let b = real_blocks(u.description());
        let mut all = Vec::new();
        for name in ["heat_coeff", "beta"] {
            let vrs = b[name].vrs();
            let mut out = vec![0.0; vrs.len()];
            u.get_real(&vrs, &mut out).unwrap();
            all.extend(out);
        }
        all
    };
    let hot = |u: &mut InProcess<hotbed::dem::DemUnit>| {
        let vrs = real_blocks(u.description())["T_gas"].vrs();
        u.set_real(&vrs, &vec![900.0; vrs.len()]).unwrap();
    };
    let suth = tiny_lattice("properties = \"sutherland\"");
    let mut a = unit(&suth, "a");
    hot(&mut a);
    let bytes = a.serialize().unwrap();
    a.do_step(0.0, h).unwrap();
    let mut b = unit(&suth, "b");
    b.deserialize(&bytes).unwrap();
    b.do_step(0.0, h).unwrap();
    let mut c = unit(&tiny_lattice(""), "c");
    hot(&mut c);
    c.do_step(0.0, h).unwrap();
    let (fa, fb, fc) = (fields(&mut a), fields(&mut b), fields(&mut c));
    let sum = |f: &[f64]| f.iter().sum::<f64>();
    println!(
        "sum of heat_coeff and beta: own state {:.9e}, restored {:.9e}, constant {:.9e}",
        sum(&fa),
        sum(&fb),
        sum(&fc)
    );
    assert_eq!(fnv(fa.clone()), fnv(fb));
    assert_ne!(fnv(fa), fnv(fc));
}
