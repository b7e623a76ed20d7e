//! Our units strict where FMI 2.0 says so: DefaultExperiment, stopTime, huge steps, a failed
//! step that changes nothing, and DEM heat fields built for the step the master takes. Each
//! test names the FMI 2.0 clause it checks.

mod common;

use fmi2_shell::{Log, Unit};
use hotbed::dem::DemUnit;
use hotbed::gas::GasUnit;
use hotbed::master::unit::{CoSimUnit, FmuUnit};
use hotbed::master::{Fmu, FmuInstance};
use std::path::Path;
use std::sync::Arc;

const H: f64 = 2.5e-5; // the tiny scene's macro step = dt_fluid

fn open(k: usize, name: &str) -> FmuUnit {
    let fmu = Arc::new(Fmu::open(&common::tiny_fmus()[k]).expect("open FMU"));
    FmuUnit {
        inst: FmuInstance::instantiate(fmu, name).expect("instantiate"),
    }
}

/// The resources folder of tiny FMU `k`, unpacked into `dir`.
fn resources(k: usize, dir: &Path) -> std::path::PathBuf {
    hotbed::master::archive::extract(&common::tiny_fmus()[k], dir).unwrap();
    dir.join("resources")
}

/// FMI 2.0 §2.2.5 (DefaultExperiment): both model descriptions give startTime 0, the scene's
/// stopTime and its macro step as stepSize.
#[test]
fn fmi2_2_2_5_default_experiment_in_both_model_descriptions() {
    let scene = common::tiny();
    for k in 0..2 {
        let fmu = Fmu::open(&common::tiny_fmus()[k]).unwrap();
        let e = fmu
            .description
            .default_experiment
            .clone()
            .expect("a DefaultExperiment");
        assert_eq!(e.start_time, Some(0.0));
        assert_eq!(e.stop_time, Some(scene.time.t_end));
        assert_eq!(e.step_size, Some(scene.macro_step()));
        assert_eq!(e.step_size, Some(H));
    }
}

/// FMI 2.0 §4.2.3 (fmi2DoStep; stopTime of fmi2SetupExperiment): both units refuse a step
/// past stopTime and a huge step (1e300 s: today's alternative is a hang) at once with
/// fmi2Error and a logged reason, and step on normally afterwards.
#[test]
fn fmi2_4_2_3_units_refuse_huge_steps_and_steps_past_stop_time() {
    for k in 0..2 {
        let name = if k == 0 { "gas" } else { "dem" };
        let mut u = open(k, name);
        u.setup(0.0, None).unwrap();
        u.enter_init().unwrap();
        u.exit_init().unwrap();
        let e = u.do_step(0.0, 1e300).unwrap_err().to_string();
        assert!(
            e.contains("internal steps") && e.contains("fmi2Error"),
            "{e}"
        );
        let e = u.do_step(0.0, 30.0).unwrap_err().to_string();
        // Refused by the internal-step limit before any step is taken (the message says so).
        assert!(e.contains("internal steps"), "{e}");
        u.do_step(0.0, H).unwrap();
        // With a stopTime.
        let mut u = open(k, name);
        u.setup(0.0, Some(2.0 * H)).unwrap();
        u.enter_init().unwrap();
        u.exit_init().unwrap();
        let e = u.do_step(0.0, 3.0 * H).unwrap_err().to_string();
        assert!(e.contains("past the stopTime"), "{e}");
        u.do_step(0.0, H).unwrap();
        u.do_step(H, H).unwrap();
        let e = u.do_step(2.0 * H, H).unwrap_err().to_string();
        assert!(e.contains("past the stopTime"), "{e}");
    }
}

/// FMI 2.0 §4.2.3 (fmi2DoStep returns fmi2Error: the slave's state is as before the call,
/// our unit contract): a snapshot that cannot be written fails the step, and the unit's time
/// and state are exactly those before it (gas and DEM).
#[test]
fn fmi2_4_2_3_failed_step_leaves_time_and_state_as_before() {
    let log = Log::silent();
    // Gas: VTK snapshots every step into a folder that cannot exist.
    let dir = tempfile::tempdir().unwrap();
    let res = resources(0, dir.path());
    let scene = std::fs::read_to_string(res.join("scene.toml")).unwrap();
    let scene: String = scene
        .lines()
        .map(|l| {
            if l.trim_start().starts_with("vtk_interval") {
                "vtk_interval = 2.5e-5".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(res.join("scene.toml"), scene).unwrap();
    let mut g = GasUnit::instantiate(Some(&res), &log).unwrap();
    let out_dir = g.variables().find("output_dir").unwrap();
    g.set_string(out_dir, "/dev/null/not-a-folder").unwrap();
    g.enter_initialization(&log).unwrap();
    g.exit_initialization(&log).unwrap();
    let before = bincode::serialize(&g.save_state()).unwrap();
    let e = g.do_step(0.0, H, &log).unwrap_err();
    assert!(e.contains("VTK"), "{e}");
    assert_eq!(g.time(), 0.0, "gas time unchanged");
    assert_eq!(bincode::serialize(&g.save_state()).unwrap(), before);
    // DEM: snapshots into a folder that is replaced by a file after initialisation.
    let dir = tempfile::tempdir().unwrap();
    let res = resources(1, dir.path());
    let snaps = dir.path().join("snaps");
    let mut d = DemUnit::instantiate(Some(&res), &log).unwrap();
    let v = |u: &DemUnit, n: &str| u.variables().find(n).unwrap();
    d.set_string(v(&d, "output_dir"), &snaps.display().to_string())
        .unwrap();
    d.set_real(v(&d, "vtk_interval"), 0, &[H]).unwrap();
    d.enter_initialization(&log).unwrap();
    d.exit_initialization(&log).unwrap();
    std::fs::remove_dir_all(&snaps).unwrap();
    std::fs::write(&snaps, "a file where the folder was").unwrap();
    let before = bincode::serialize(&d.save_state()).unwrap();
    assert!(d.do_step(0.0, H, &log).is_err());
    assert_eq!(d.time(), 0.0, "DEM time unchanged");
    assert_eq!(bincode::serialize(&d.save_state()).unwrap(), before);
    // With noSetFMUStatePriorToCurrentPoint = true the DEM keeps no rollback copy: the failed
    // step is still reported, the particles are left part-way, and the master's saved state
    // (the way on after fmi2Error, FMI 2.0 §2.1.3) restores them exactly.
    let saved = d.save_state();
    d.set_no_set_prior(true);
    assert!(d.do_step(0.0, H, &log).is_err());
    assert_ne!(bincode::serialize(&d.save_state()).unwrap(), before);
    d.restore_state(&saved).unwrap();
    assert_eq!(bincode::serialize(&d.save_state()).unwrap(), before);
}

/// The DEM's heat fields are exponential-exact for the communication step the master takes,
/// not only for the scene's macro step: after a step of 4 h the published heat_coeff and
/// heat_source are those built for 4 h.
#[test]
fn dem_heat_fields_built_for_the_step_taken() {
    let log = Log::silent();
    let dir = tempfile::tempdir().unwrap();
    let res = resources(1, dir.path());
    let mut d = DemUnit::instantiate(Some(&res), &log).unwrap();
    d.enter_initialization(&log).unwrap();
    d.exit_initialization(&log).unwrap();
    let cells = d.save_state().outputs.heat_coeff.len();
    let read = |d: &DemUnit, name: &str| {
        let mut v = vec![0.0; cells];
        d.get_real(d.variables().find(name).unwrap(), 0, &mut v)
            .unwrap();
        v
    };
    // Hot gas so that there is something to exchange.
    let t_gas = d.variables().find("T_gas").unwrap();
    d.set_real(t_gas, 0, &vec![500.0; cells]).unwrap();
    let h = 4.0 * H;
    d.do_step(0.0, h, &log).unwrap();
    d.do_step(h, h, &log).unwrap();
    let state = d.save_state();
    let (hc, hs) = (read(&d, "heat_coeff"), read(&d, "heat_source"));
    let mut s = d.solver().clone();
    let for_h = s.coupling_fields(&state.inputs, h);
    let mut s = d.solver().clone();
    let for_macro = s.coupling_fields(&state.inputs, H);
    assert_eq!(hc, for_h.heat_coeff);
    assert_eq!(hs, for_h.heat_source);
    assert_ne!(
        hc, for_macro.heat_coeff,
        "built for the step taken, not the macro step"
    );
    assert!(hc.iter().any(|&x| x > 0.0));
    // Exponential-exact: per particle (1 - e^{-H}) / H with H = hA dt / (m cp), so the
    // coefficient for the longer step is smaller.
    let (a, b): (f64, f64) = (hc.iter().sum(), for_macro.heat_coeff.iter().sum());
    assert!(a < b, "{a} vs {b}");
}

/// A change of step size that the kept heat rates cannot take is refused with the reason, not
/// run into an overshoot: with a particle heat capacity so small that the particles reach the
/// gas temperature within one macro step (hA h / (m cp) ~ 10), rates built for h used over 4 h
/// would close 4 times the temperature difference. Steps of h (and shorter) run.
#[test]
fn dem_refuses_a_step_whose_heat_rates_would_overshoot() {
    let log = Log::silent();
    let dir = tempfile::tempdir().unwrap();
    let res = resources(1, dir.path());
    let mut d = DemUnit::instantiate(Some(&res), &log).unwrap();
    let cp = d.variables().find("particle_cp").unwrap();
    d.set_real(cp, 0, &[1e-3]).unwrap();
    d.enter_initialization(&log).unwrap();
    d.exit_initialization(&log).unwrap();
    let cells = d.save_state().outputs.heat_coeff.len();
    let t_gas = d.variables().find("T_gas").unwrap();
    d.set_real(t_gas, 0, &vec![500.0; cells]).unwrap();
    let before = bincode::serialize(&d.save_state()).unwrap();
    let e = d.do_step(0.0, 4.0 * H, &log).unwrap_err();
    assert!(e.contains("overshoot") && e.contains("factor"), "{e}");
    assert_eq!(bincode::serialize(&d.save_state()).unwrap(), before);
    d.do_step(0.0, H, &log).unwrap();
    d.do_step(H, 0.5 * H, &log)
        .unwrap_or_else(|e| panic!("a shorter step: {e}"));
    // Exponential-exact steps: the particles (300 K) approach the 500 K gas, never pass it.
    let t = &d.solver().particles.temperature;
    let (lo, hi) = t
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
    assert!(
        lo > 400.0 && hi <= 500.0,
        "particle temperatures {lo} .. {hi} K"
    );
}

/// A closed box for the gas unit (no flux through any wall): its enthalpy changes only by the
/// interphase heat.
const CLOSED: &str = r#"
name = "closed-box"
[time]
t_end = 1
dt_fluid = 1e-3
dem_substeps = 10
[domain]
lx = 0.04
ly = 0.01
lz = 0.08
cells = [4, 2, 8]
[gas]
model = "ideal_gas"
viscosity = 1.8e-5
conductivity = 0.026
cp = 1010
temperature = 300
tolerance = 1e-12
[gas.boundaries]
x_min = { kind = "no_slip" }
x_max = { kind = "no_slip" }
y_min = { kind = "no_slip" }
y_max = { kind = "no_slip" }
z_min = { kind = "no_slip" }
z_max = { kind = "no_slip" }
[particles]
diameter = 0.002
density = 2500
cp = 840
temperature = 300
e_n = 0.9
beta_0 = 0.33
k_n = 1000
[particles.bed]
kind = "fill"
height = 0.02
"#;

/// The gas side of the exchange for any communication step: over a step of 4 fluid steps the
/// gas unit's enthalpy rises by exactly h V sum(heat_source - heat_coeff T^{n+1}), T^{n+1} the
/// T_gas it then reports (what the DEM is sent), as the particles' side assumes.
#[test]
fn gas_takes_the_interphase_heat_of_the_whole_step_with_the_temperature_it_reports() {
    let log = Log::silent();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("scene.toml"), CLOSED).unwrap();
    let mut g = GasUnit::instantiate(Some(dir.path()), &log).unwrap();
    g.enter_initialization(&log).unwrap();
    g.exit_initialization(&log).unwrap();
    let cells = 64;
    let vc = 0.01 * 0.005 * 0.01;
    let find = |g: &GasUnit, n: &str| g.variables().find(n).unwrap();
    let hc: Vec<f64> = (0..cells)
        .map(|c| if c % 3 == 0 { 4e4 } else { 0.0 })
        .collect();
    let hs: Vec<f64> = (0..cells)
        .map(|c| hc[c] * 400.0 + 1e5 * (c % 5) as f64)
        .collect();
    g.set_real(find(&g, "heat_coeff"), 0, &hc).unwrap();
    g.set_real(find(&g, "heat_source"), 0, &hs).unwrap();
    let enthalpy = |g: &GasUnit| {
        let mut v = [0.0];
        g.get_real(find(g, "gas_enthalpy"), 0, &mut v).unwrap();
        v[0]
    };
    let mut t = 0.0;
    for h in [1e-3, 4e-3] {
        let h0 = enthalpy(&g);
        g.do_step(t, h, &log).unwrap();
        t += h;
        let mut tg = vec![0.0; cells];
        g.get_real(find(&g, "T_gas"), 0, &mut tg).unwrap();
        let q: f64 = (0..cells).map(|c| h * vc * (hs[c] - hc[c] * tg[c])).sum();
        let rise = enthalpy(&g) - h0;
        println!("h = {h}: enthalpy rise {rise:.9e} J, exchanged {q:.9e} J");
        assert!(q.abs() > 1e-3, "{q}");
        assert!(
            (rise - q).abs() <= 1e-7 * q.abs(),
            "h = {h}: enthalpy rise {rise} J vs exchanged heat {q} J"
        );
    }
}

/// The in-process path applies the same fmi2DoStep checks as the FMI shell (FMI 2.0 §4.2.3:
/// stopTime; the internal-step limit), so both paths refuse the same steps.
#[test]
fn fmi2_4_2_3_in_process_path_checks_steps_like_the_shell() {
    use hotbed::master::inprocess::InProcess;
    let dir = tempfile::tempdir().unwrap();
    let res = resources(0, dir.path());
    let mut g = InProcess::<GasUnit>::new("gas", &res).unwrap();
    g.setup(0.0, Some(2.0 * H)).unwrap();
    g.enter_init().unwrap();
    g.exit_init().unwrap();
    let e = g.do_step(0.0, 3.0 * H).unwrap_err().to_string();
    assert!(e.contains("past the stopTime"), "{e}");
    let mut g = InProcess::<GasUnit>::new("gas", &res).unwrap();
    g.setup(0.0, None).unwrap();
    g.enter_init().unwrap();
    g.exit_init().unwrap();
    let e = g.do_step(0.0, 1e300).unwrap_err().to_string();
    assert!(e.contains("internal steps"), "{e}");
    g.do_step(0.0, H).unwrap();
}
