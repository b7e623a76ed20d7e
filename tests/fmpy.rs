//! fmpy as an independent FMI master: its validator on each exported FMU, a standalone
//! simulation of each (only simulating catches a missing symbol: the validator never loads the
//! library), and the fmpy Gauss-Seidel example against the Rust master, to round-off.

mod common;

use hotbed::run::{run_units, RunOptions};
use std::process::Command;

fn python(code: &str, args: &[&str]) -> Option<String> {
    let py = common::python()?;
    let out = Command::new(&py)
        .arg("-c")
        .arg(code)
        .args(args)
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .expect("run python");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "python failed:\n{text}");
    Some(text)
}

#[test]
fn fmpy_validates_both_fmus() {
    for fmu in common::tiny_fmus() {
        let code = "import sys\nfrom fmpy.validation import validate_fmu\n\
                    p = validate_fmu(sys.argv[1])\nprint('\\n'.join(p))\nsys.exit(1 if p else 0)";
        if let Some(text) = python(code, &[fmu.to_str().unwrap()]) {
            println!("{}: valid {text}", fmu.display());
        }
    }
}

#[test]
fn fmpy_simulates_each_fmu_alone() {
    // Each unit alone with its inputs at their start values (prescribed fields): 8 steps.
    let code = "import sys\nfrom fmpy import simulate_fmu\n\
        r = simulate_fmu(sys.argv[1], stop_time=2e-4, step_size=2.5e-5, output=[sys.argv[2]])\n\
        v = r[sys.argv[2]]\nimport math\n\
        assert len(v) >= 8 and all(math.isfinite(x) for x in v), v\nprint(sys.argv[2], v[-1])";
    let [gas, dem] = common::tiny_fmus();
    if let Some(t) = python(code, &[gas.to_str().unwrap(), "gas_mass"]) {
        println!("{t}");
    }
    if let Some(t) = python(code, &[dem.to_str().unwrap(), "mean_particle_temperature"]) {
        println!("{t}");
    }
}

#[test]
fn fmpy_gauss_seidel_example_matches_the_rust_master() {
    let Some(py) = common::python() else { return };
    let [gas, dem] = common::tiny_fmus();
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("fmpy.json");
    let t_end = 2.5e-4;
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/fmpy_gauss_seidel.py");
    let out = Command::new(py)
        .args([script, gas.to_str().unwrap(), dem.to_str().unwrap()])
        .args([
            "--t-end",
            &t_end.to_string(),
            "--out",
            json.to_str().unwrap(),
        ])
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    // The Rust master, same FMUs, same scheme (DEM first).
    std::env::set_var("RAYON_NUM_THREADS", "2");
    let units = hotbed::run::open_fmus(&[("gas", gas.clone()), ("dem", dem.clone())]).unwrap();
    let opts = RunOptions {
        scheme: Some("gauss_seidel_dem_first".into()),
        t_end: Some(t_end),
        quiet: true,
        no_output: true,
        ..Default::default()
    };
    let rec = run_units(&common::tiny(), units, dir.path(), &opts).unwrap();
    let last = rec.last.unwrap();
    for (name, rust) in [("T_gas", &last.t_gas), ("porosity", &last.porosity)] {
        let py: Vec<f64> = v[name]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert_eq!(py.len(), rust.len());
        // Same binaries, same inputs, same order of calls: equal to round-off (here exactly).
        for (c, (a, b)) in py.iter().zip(rust.iter()).enumerate() {
            assert!(
                (a - b).abs() <= 1e-12 * b.abs().max(1.0),
                "{name}[{c}]: fmpy {a} vs Rust {b}"
            );
        }
    }
}
