//! Ready for naive masters (issue 11, part 6): the exported FMUs' coupling inputs start at the
//! other unit's initial output fields, so a master that steps before any exchange (Jacobi
//! from start values) steps the bed it will get, not porosity 1 and no drag.
//!
//! FMI 2.0 §2.2.7 (ScalarVariable `start`: the initial value of an input until it is set) and
//! §4.2.4 (the master may step right after fmi2ExitInitializationMode); third-party masters:
//! cofmupy 1.0 (Jacobi and Gauss-Seidel over fmpy's per-variable calls, its own loop).

mod common;

use hotbed::master::{CoSimUnit, Connections, System};
use std::path::Path;
use std::process::Command;

/// Steps of the naive runs: 2.5 ms of the tiny scene, before the jet switches off at 3 ms.
const STEPS: usize = 100;

fn open(gas: &Path, dem: &Path) -> Vec<Box<dyn CoSimUnit>> {
    let mut units =
        hotbed::run::open_fmus(&[("gas", gas.to_path_buf()), ("dem", dem.to_path_buf())])
            .expect("open the tiny FMUs");
    for u in units.iter_mut() {
        u.setup(0.0, None).unwrap();
        u.enter_init().unwrap();
        u.exit_init().unwrap();
    }
    units
}

fn block(u: &mut dyn CoSimUnit, name: &str) -> Vec<f64> {
    let b = hotbed::master::unit::resolve(u.description(), name).expect(name);
    let vrs = b.vrs();
    let mut out = vec![0.0; vrs.len()];
    u.get_real(&vrs, &mut out).unwrap();
    out
}

fn starts(u: &dyn CoSimUnit, name: &str) -> Vec<f64> {
    let b = hotbed::master::unit::resolve(u.description(), name).expect(name);
    b.vrs()
        .iter()
        .map(|&vr| {
            let v = u
                .description()
                .model_variables
                .iter()
                .find(|v| v.value_reference == vr && v.real().is_some())
                .unwrap();
            v.real().unwrap().start.expect("an input has a start value")
        })
        .collect()
}

/// Bed weight per unit bottom area \[Pa\] of the tiny scene's particles.
fn bed_weight_pa(n_particles: usize) -> f64 {
    let s = common::tiny();
    let d = s.particles.diameter;
    let m = s.particles.density * std::f64::consts::PI / 6.0 * d * d * d;
    let g = s.gas.gravity.iter().map(|x| x * x).sum::<f64>().sqrt();
    n_particles as f64 * m * g / (s.domain.lx * s.domain.ly)
}

fn n_particles(u: &mut dyn CoSimUnit) -> usize {
    let vr = hotbed::master::unit::resolve(u.description(), "n_particles")
        .unwrap()
        .first_vr;
    let mut n = [0i32];
    u.get_integer(&[vr], &mut n).unwrap();
    n[0] as usize
}

/// The gas unit's `pressure_drop` after each of `STEPS` macro steps under hotbed's own
/// `scheme`, which exchanges every connection before each step.
fn hotbed_series(gas: &Path, dem: &Path, scheme: &str) -> Vec<f64> {
    let units = open(gas, dem);
    let mut sys = System {
        links: Connections::by_name(&units).unwrap(),
        units,
    };
    let scene = common::tiny();
    let mut s = hotbed::schemes::scheme_from_name(scheme, &sys.units, &scene.coupling).unwrap();
    s.prepare(&mut sys).unwrap();
    let h = scene.macro_step();
    (0..STEPS)
        .map(|k| {
            s.advance(&mut sys, k as f64 * h, h).unwrap();
            block(sys.units[0].as_mut(), "pressure_drop")[0]
        })
        .collect()
}

/// FMI 2.0 §2.2.7: every coupling input's start value is the connected output right after
/// fmi2ExitInitializationMode (bit for bit), and an input read before any fmi2SetReal
/// returns its start value; the gas's porosity starts at the bed, with drag and heat fields.
#[test]
fn fmi2_2_2_7_coupling_inputs_start_at_the_other_units_initial_fields() {
    let [gas, dem] = common::tiny_fmus();
    let mut u = open(gas, dem);
    for (to, from, names) in [
        (0, 1, &hotbed::gas::unit::INPUT_FIELDS[..]),
        (1, 0, &hotbed::dem::unit::INPUT_FIELDS[..]),
    ] {
        for name in names {
            let start = starts(u[to].as_ref(), name);
            let now = block(u[to].as_mut(), name);
            let source = block(u[from].as_mut(), name);
            let unit = u[to].name().to_string();
            assert_eq!(start, now, "{unit}: `{name}` before any set");
            assert_eq!(
                start, source,
                "{unit}: `{name}` start vs the other unit's output"
            );
        }
    }
    let g = u[0].as_ref();
    let eps = starts(g, "porosity");
    let min = eps.iter().cloned().fold(1.0, f64::min);
    assert!(min < 0.7, "the bed is in the porosity starts: min {min}");
    assert!(starts(g, "beta").iter().any(|&b| b > 100.0), "drag starts");
    assert!(
        starts(g, "heat_coeff").iter().any(|&b| b > 0.0),
        "heat starts"
    );
}

/// FMI 2.0 §4.2.4: a master that steps right after initialisation from the start values and
/// exchanges after each step (Jacobi from start values) computes exactly what hotbed's Jacobi
/// computes (it exchanges before each step): the same pressure drop, bit for bit.
#[test]
fn fmi2_4_2_4_jacobi_from_start_values_equals_jacobi_after_an_exchange() {
    let [gas, dem] = common::tiny_fmus();
    let want = hotbed_series(gas, dem, "jacobi");
    let mut u = open(gas, dem);
    let links = Connections::by_name(&u).unwrap();
    let h = common::tiny().macro_step();
    let mut got = Vec::new();
    let mut links = links;
    for k in 0..STEPS {
        for x in u.iter_mut() {
            x.do_step(k as f64 * h, h).unwrap();
        }
        links.transfer(&mut u, None).unwrap();
        got.push(block(u[0].as_mut(), "pressure_drop")[0]);
    }
    assert_eq!(got, want);
}

const COFMUPY: &str = r#"
import json, struct, sys
from fmpy import read_model_description
from cofmupy import Coordinator
gas_path, dem_path, method, n = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
mds = {"gas": read_model_description(gas_path), "dem": read_model_description(dem_path)}
outs = {u: {v.name for v in md.modelVariables if v.causality == "output"} for u, md in mds.items()}
fmus, conns = [], []
for u, path in (("gas", gas_path), ("dem", dem_path)):
    # cofmupy 1.0 sets every input to 0 before the first step unless the configuration's
    # "initialization" lists a value: a naive user copies the model description's starts.
    init = {v.name: float(v.start) for v in mds[u].modelVariables if v.causality == "input"}
    fmus.append({"id": u, "path": path, "initialization": init})
    other = "dem" if u == "gas" else "gas"
    for v in mds[u].modelVariables:
        if v.causality == "input" and v.name in outs[other]:
            conns.append({"source": {"id": other, "variable": v.name},
                          "target": [{"id": u, "variable": v.name}]})
c = Coordinator()
c.start({"fmus": fmus, "connections": conns, "cosim_method": method})
h = float(mds["gas"].defaultExperiment.stepSize)
dp = []
for k in range(n):
    out = c.master.do_step(h, record_outputs=False)
    dp.append(float(out["gas"]["pressure_drop"][0]))
# The bits of each double (a JSON number may lose the last digit on the way).
bits = [struct.unpack("<Q", struct.pack("<d", x))[0] for x in dp]
print(json.dumps({"dp": bits, "connections": len(conns), "sequence": c.master.sequence_order}))
"#;

fn cofmupy(py: &str, gas: &Path, dem: &Path, method: &str) -> (Vec<f64>, usize, String) {
    let out = Command::new(py)
        .arg("-c")
        .arg(COFMUPY)
        .args([gas.to_str().unwrap(), dem.to_str().unwrap(), method])
        .arg(STEPS.to_string())
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "cofmupy {method}: {text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let last = text.lines().last().unwrap_or_default();
    let v: serde_json::Value = serde_json::from_str(last).unwrap();
    let dp = v["dp"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| f64::from_bits(x.as_u64().unwrap()))
        .collect();
    (
        dp,
        v["connections"].as_u64().unwrap() as usize,
        v["sequence"].to_string(),
    )
}

/// cofmupy 1.0 over the exported FMUs, Jacobi and Gauss-Seidel, from the start values
/// (FMI 2.0 §2.2.7) with every cell a connection (832 on the tiny grid): the gas's pressure
/// drop equals hotbed's own Jacobi / Gauss-Seidel (in cofmupy's order) series bit for bit,
/// peaks well below 5 kPa during the start-up transient and settles within a factor 2 of the
/// bed weight per area. With the porosity-1 starts of FMUs without `start_inputs.bin` the same
/// Jacobi loop sees the whole bed appear in one step and the pressure drop jumps above 10 kPa.
#[test]
fn cofmupy_jacobi_and_gauss_seidel_step_a_sane_bed_from_start_values() {
    let Some(py) = common::cofmupy_python() else {
        return;
    };
    let [gas, dem] = common::tiny_fmus();
    let weight = {
        let mut u = open(gas, dem);
        bed_weight_pa(n_particles(u[1].as_mut()))
    };
    for method in ["jacobi", "gauss_seidel"] {
        let (dp, n_conn, seq) = cofmupy(&py, gas, dem, method);
        let cells = common::tiny().domain.grid().cells();
        assert_eq!(n_conn, 13 * cells);
        // One loop of both units; cofmupy's graph engine orders it differently from run to
        // run (Python's string hashing), which matters for Gauss-Seidel only.
        let ours = match (method, seq.as_str()) {
            ("jacobi", r#"[["gas","dem"]]"# | r#"[["dem","gas"]]"#) => "jacobi",
            (_, r#"[["gas","dem"]]"#) => "gauss_seidel_gas_first",
            (_, r#"[["dem","gas"]]"#) => "gauss_seidel_dem_first",
            _ => panic!("cofmupy sequence {seq}: expected one loop of gas and dem"),
        };
        let max = dp.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let tail = &dp[STEPS - 40..];
        let mean = tail.iter().sum::<f64>() / tail.len() as f64;
        println!(
            "cofmupy {method} ({seq}, as hotbed {ours}): max |dp| {max:.0} Pa, mean of the \
             last 40 steps {mean:.1} Pa, bed weight {weight:.1} Pa"
        );
        assert!(max < 5e3, "{method}: pressure drop peaks at {max} Pa");
        assert!(
            mean > 0.5 * weight && mean < 2.0 * weight,
            "{method}: pressure drop {mean} Pa for a bed weight of {weight} Pa"
        );
        assert_eq!(
            dp,
            hotbed_series(gas, dem, ours),
            "cofmupy {method} vs {ours}"
        );
    }
    // The same loop over FMUs whose inputs start as before (porosity 1, no drag).
    let dir = tempfile::tempdir().unwrap();
    let scene = common::tiny();
    let old_gas =
        hotbed::export::export_unit::<hotbed::gas::GasUnit>(&scene, Vec::new(), dir.path())
            .unwrap();
    let (dp, _, _) = cofmupy(&py, &old_gas, dem, "jacobi");
    let max = dp.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    println!("cofmupy jacobi, porosity-1 starts: max |dp| {max:.0} Pa");
    assert!(max > 1e4, "without start fields: {max} Pa");
}
