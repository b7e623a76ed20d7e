//! fmpy as the master, gas first: the heat the particles gain equals, to round-off, what the
//! gas loses through the exchanged fields (h V sum(heat_source - heat_coeff T_gas^{n+1})), at
//! the scene's macro step and at four times it (FMI 2.0 §4.2.3: any communicationStepSize the
//! FMU accepts; canHandleVariableCommunicationStepSize="true").

mod common;

use std::process::Command;

const SCRIPT: &str = r#"
import importlib.util, json, sys
import numpy as np
spec = importlib.util.spec_from_file_location("ex", sys.argv[1])
ex = importlib.util.module_from_spec(spec)
spec.loader.exec_module(ex)
gas_path, dem_path, h, n, vc = sys.argv[2], sys.argv[3], float(sys.argv[4]), int(sys.argv[5]), float(sys.argv[6])
gas, dem = ex.Unit(gas_path, "gas"), ex.Unit(dem_path, "dem")
for u in (gas, dem):
    u.fmu.setupExperiment(startTime=0.0, stopTime=n * h)
    u.fmu.enterInitializationMode()
    u.fmu.exitInitializationMode()
def links(src, dst):
    return [k for k, (c, _) in src.blocks.items() if c == "output"
            and k in dst.blocks and dst.blocks[k][0] == "input"]
g2d, d2g = links(gas, dem), links(dem, gas)
hp = lambda: dem.get("particle_enthalpy")[0]
dh, q, q_abs = 0.0, 0.0, 0.0
for k in range(n):
    t = k * h
    hs, hc = dem.get("heat_source"), dem.get("heat_coeff")
    for name in d2g:
        gas.set(name, dem.get(name))
    gas.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)  # raises on error
    tg = gas.get("T_gas")
    for name in g2d:
        dem.set(name, gas.get(name))
    h0 = hp()
    dem.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
    dh += hp() - h0
    qk = h * vc * float(np.sum(hs - hc * tg))
    q += qk
    q_abs += abs(qk)
for u in (gas, dem):
    u.fmu.terminate()
    u.fmu.freeInstance()
print(json.dumps({"dh": dh, "q": q, "q_abs": q_abs}))
"#;

#[test]
fn fmi2_4_2_3_gas_particle_heat_exchange_conservative_at_two_step_sizes_through_fmpy() {
    let Some(py) = common::python() else { return };
    let [gas, dem] = common::tiny_fmus();
    let scene = common::tiny();
    let vc = scene.domain.grid().cell_volume();
    let h = scene.macro_step();
    let example = concat!(env!("CARGO_MANIFEST_DIR"), "/examples/fmpy_gauss_seidel.py");
    for (step, n) in [(h, 24), (4.0 * h, 6)] {
        let out = Command::new(&py)
            .arg("-c")
            .arg(SCRIPT)
            .args([example, gas.to_str().unwrap(), dem.to_str().unwrap()])
            .args([step.to_string(), n.to_string(), vc.to_string()])
            .env("RAYON_NUM_THREADS", "2")
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout).to_string();
        assert!(
            out.status.success(),
            "{text}{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_str(text.trim()).unwrap();
        let (dh, q, q_abs) = (
            v["dh"].as_f64().unwrap(),
            v["q"].as_f64().unwrap(),
            v["q_abs"].as_f64().unwrap(),
        );
        println!(
            "h = {step:e} s, {n} steps: particles {dh:.9e} J, gas {q:.9e} J, sum {:.2e} J",
            dh + q
        );
        assert!(q_abs > 0.0 && dh > 0.0, "no heat exchanged: {dh} {q}");
        assert!(
            (dh + q).abs() <= 1e-9 * q_abs + 1e-11 * n as f64,
            "h = {step}: particles gain {dh} J but the gas gives {} J",
            -q
        );
    }
}
