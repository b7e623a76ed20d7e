//! SSP 1.0 (issue 11, part 5): `hotbed export SCENE --ssp` writes `SCENE.ssp`; it validates
//! against the SSP 1.0 schemas (the normative XSDs fmpy 0.3.32 ships: SystemStructureDescription,
//! SystemStructureCommon, and SystemStructureParameterValues for the inline parameter sets,
//! which the SSD schema admits only as lax xs:any), `hotbed cosim` runs it, and fmpy's own SSP
//! simulation (`fmpy.ssp.simulation.simulate_ssp`) runs it too.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

/// The tiny scene's two FMUs and its `.ssp`, exported into `dir`.
fn export(dir: &Path) -> ([PathBuf; 2], PathBuf) {
    let scene = common::tiny();
    let fmus = hotbed::export::export_scene(&scene, dir).expect("export");
    let ssp = hotbed::ssp::export_scene_ssp(&scene, &fmus, dir).expect("export the .ssp");
    (fmus, ssp)
}

fn python(py: &str, script: &str, args: &[&str]) -> serde_json::Value {
    let out = Command::new(py)
        .arg("-c")
        .arg(script)
        .args(args)
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(text.lines().last().unwrap_or_default()).unwrap()
}

const VALIDATE: &str = r#"
import json, os, sys, zipfile
from lxml import etree
import fmpy.ssp.ssd as ssd
schema_dir = os.path.join(os.path.dirname(ssd.__file__), "schema")
# read_ssd validates SystemStructure.ssd against schema/SystemStructureDescription.xsd (SSP 1.0)
# and raises with the schema's messages otherwise.
s = ssd.read_ssd(sys.argv[1])
with zipfile.ZipFile(sys.argv[1]) as z:
    names = z.namelist()
    root = etree.fromstring(z.read("SystemStructure.ssd"))
ssv = etree.XMLSchema(file=os.path.join(schema_dir, "SystemStructureParameterValues.xsd"))
sets = root.findall(".//{http://ssp-standard.org/SSP1/SystemStructureParameterValues}ParameterSet")
errors = []
for p in sets:
    if not ssv.validate(etree.fromstring(etree.tostring(p))):
        errors += [str(e) for e in ssv.error_log]
print(json.dumps({
    "version": s.version, "name": s.name, "entries": names,
    "components": [[c.name, c.source, c.type, len(c.connectors),
                    sum(len(p.parameters) for b in c.parameterBindings for p in b.parameterValues)]
                   for c in s.system.elements],
    "connections": len(s.system.connections), "parameter_sets": len(sets), "ssv_errors": errors,
}))
"#;

/// SSP 1.0 SystemStructureDescription.xsd / SystemStructureParameterValues.xsd: the package's
/// SystemStructure.ssd (at the archive root; FMUs under `resources/`, referenced by relative
/// `source` URIs as the schema's Component documentation requires) validates; both units are
/// FMU components with a connector for every input, output and parameter element, every
/// connection is listed (13 fields x cells) and every parameter is bound to its start value.
#[test]
fn ssp_1_0_package_validates_against_the_schemas() {
    let Some(py) = common::python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let ([gas, dem], ssp) = export(dir.path());
    assert_eq!(ssp.file_name().unwrap(), "tiny.ssp");
    let v = python(&py, VALIDATE, &[ssp.to_str().unwrap()]);
    assert_eq!(v["version"], "1.0");
    assert_eq!(v["name"], "tiny");
    assert_eq!(v["ssv_errors"], serde_json::json!([]));
    assert_eq!(v["parameter_sets"], 2);
    let cells = common::tiny().domain.grid().cells();
    assert_eq!(v["connections"].as_u64().unwrap() as usize, 13 * cells);
    let entries: Vec<&str> = v["entries"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap())
        .collect();
    assert_eq!(
        entries,
        [
            "SystemStructure.ssd",
            "resources/hotbed_dem.fmu",
            "resources/hotbed_gas.fmu"
        ]
    );
    for (k, (name, fmu)) in [("dem", &dem), ("gas", &gas)].into_iter().enumerate() {
        let md = hotbed::ssp::fmu_model_description(fmu).unwrap();
        use modeldescription::Causality as C;
        let count = |c: &[C]| {
            md.model_variables
                .iter()
                .filter(|v| c.contains(&v.causality))
                .count()
        };
        let c = &v["components"][k];
        assert_eq!(c[0], name);
        assert_eq!(c[1], format!("resources/hotbed_{name}.fmu"));
        assert_eq!(c[2], "application/x-fmu-sharedlibrary");
        assert_eq!(
            c[3].as_u64().unwrap() as usize,
            count(&[C::Input, C::Output, C::Parameter])
        );
        assert_eq!(c[4].as_u64().unwrap() as usize, count(&[C::Parameter]));
    }
    // The FMUs in the package are the exported ones, byte for byte.
    let (tmp, ssd) = hotbed::ssp::open(&ssp).unwrap();
    for (c, f) in ssd.components.iter().zip([&dem, &gas]) {
        assert_eq!(
            std::fs::read(tmp.path().join(&c.source)).unwrap(),
            std::fs::read(f).unwrap()
        );
    }
    assert_eq!(ssd.step, Some(common::tiny().macro_step()));
    assert_eq!(ssd.stop_time, Some(common::tiny().time.t_end));
}

fn column(csv: &Path, name: &str) -> Vec<f64> {
    let text = std::fs::read_to_string(csv).unwrap();
    let mut lines = text.lines();
    let k = lines
        .next()
        .unwrap()
        .split(',')
        .position(|h| h == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    lines
        .map(|l| l.split(',').nth(k).unwrap().parse().unwrap())
        .collect()
}

/// `hotbed cosim SCENE.ssp` runs the package (components, connections, parameter bindings,
/// DefaultExperiment stopTime, hotbed's step/scheme annotation) exactly as the equivalent TOML
/// system of the same FMUs: the same cosim.csv, byte for byte.
#[test]
fn hotbed_cosim_runs_the_ssp_as_the_toml_system() {
    let dir = tempfile::tempdir().unwrap();
    let (_, ssp) = export(dir.path());
    let scene = common::tiny();
    let toml = dir.path().join("system.toml");
    std::fs::write(
        &toml,
        format!(
            "t_end = {}\nstep = {}\nscheme = \"{}\"\n[[unit]]\nname = \"dem\"\nfmu = \
             \"hotbed_dem.fmu\"\n[[unit]]\nname = \"gas\"\nfmu = \"hotbed_gas.fmu\"\n",
            scene.time.t_end,
            scene.macro_step(),
            scene.coupling.scheme
        ),
    )
    .unwrap();
    let a = hotbed::cosim::run(&ssp, &dir.path().join("a"), None).unwrap();
    let b = hotbed::cosim::run(&toml, &dir.path().join("b"), None).unwrap();
    let (a, b) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    assert_eq!(a, b);
    let rows = String::from_utf8(a).unwrap().lines().count();
    assert_eq!(
        rows,
        2 + (scene.time.t_end / scene.macro_step()).round() as usize
    );
}

/// A package whose component source leaves the package is refused naming it (SSP 1.0
/// Component `source`: relative URIs inside the package; ".." need not be supported).
#[test]
fn a_component_source_outside_the_package_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let (_, ssp) = export(dir.path());
    let (tmp, mut ssd) = hotbed::ssp::open(&ssp).unwrap();
    ssd.components[0].source = "../../outside.fmu".into();
    let bad = dir.path().join("bad.ssp");
    let fmus: Vec<PathBuf> = ["resources/hotbed_dem.fmu", "resources/hotbed_gas.fmu"]
        .iter()
        .map(|f| tmp.path().join(f))
        .collect();
    let files = vec![
        ("SystemStructure.ssd".to_string(), ssd.to_xml().into_bytes()),
        (
            "resources/hotbed_gas.fmu".to_string(),
            std::fs::read(&fmus[1]).unwrap(),
        ),
    ];
    hotbed::master::archive::write_fmu(&bad, &files).unwrap();
    let e = hotbed::cosim::run(&bad, &dir.path().join("o"), None).unwrap_err();
    assert!(
        e.contains("../../outside.fmu") && e.contains("not a relative path inside"),
        "{e}"
    );
}

const FMPY_SSP: &str = r#"
import json, struct, sys
import fmpy.ssp.simulation as sim
ssp, hook, n, h = sys.argv[1], sys.argv[2] == "1", int(sys.argv[3]), float(sys.argv[4])
if hook:
    # The one change to fmpy 0.3.32's simulate_ssp: its connectors start at 0.0 and are set
    # as the inputs before the first step; start them at the FMU's values (its start values).
    instantiate = sim.instantiate_fmu
    def start_at_start_values(component, *args, **kwargs):
        instantiate(component, *args, **kwargs)
        for c in component.connectors:
            if c.kind == "input":
                c.value = sim.get_value(component, c.name)
    sim.instantiate_fmu = start_at_start_values
try:
    res = sim.simulate_ssp(ssp, stop_time=(n - 0.5) * h, step_size=h)
except Exception as e:
    print(json.dumps({"error": str(e)}))
    sys.exit(0)
bits = lambda xs: [struct.unpack("<Q", struct.pack("<d", float(x)))[0] for x in xs]
print(json.dumps({"dp": bits(res["gas.pressure_drop"])}))
"#;

/// fmpy 0.3.32's SSP simulation (its own Jacobi loop, one fmi2Set/GetReal per connector)
/// runs the package on the tiny grid once its connectors start at the FMUs' start values (the
/// bed's fields, FMI 2.0 §2.2.7): the gas's pressure drop equals hotbed's Jacobi over the
/// package's FMUs at the same constant step bit for bit, and `hotbed cosim SCENE.ssp --scheme
/// jacobi` to round-off. As shipped, simulate_ssp starts every connector at 0.0 and
/// sets it before the first step: the DEM refuses T_gas = 0 (fmi2Error, logged).
#[test]
fn fmpy_simulate_ssp_runs_the_package() {
    let Some(py) = common::python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let (_, ssp) = export(dir.path());
    let h = common::tiny().macro_step();
    let n = 40;
    let s = ssp.to_str().unwrap();
    let plain = python(&py, FMPY_SSP, &[s, "0", "3", &h.to_string()]);
    assert!(
        plain["error"].as_str().unwrap_or("").contains("fmi2DoStep"),
        "{plain}"
    );
    let v = python(&py, FMPY_SSP, &[s, "1", &n.to_string(), &h.to_string()]);
    let got: Vec<f64> = v["dp"]
        .as_array()
        .unwrap_or_else(|| panic!("{v}"))
        .iter()
        .map(|x| f64::from_bits(x.as_u64().unwrap()))
        .collect();
    assert_eq!(got.len(), n);
    assert_eq!(got, hotbed_jacobi(&ssp, n));
    // `hotbed cosim` steps from t_k = k h by t_{k+1} - t_k, which differs from h in the last
    // bits (the DEM's heat coefficients are built for the step taken): equal to round-off.
    let csv = hotbed::cosim::run(&ssp, &dir.path().join("j"), Some("jacobi")).unwrap();
    let cosim = column(&csv, "gas.pressure_drop");
    // cosim.csv row 0 is t = 0; fmpy's row k holds the values after step k + 1.
    for (k, (a, b)) in got.iter().zip(&cosim[1..=n]).enumerate() {
        assert!(
            (a - b).abs() <= 1e-9 * a.abs().max(1.0),
            "step {k}: {a} vs {b}"
        );
    }
}

/// The gas's pressure drop after each of `n` steps of the scene's macro step under hotbed's
/// Jacobi scheme, over the package's own FMUs, components, connections and parameters.
fn hotbed_jacobi(ssp: &Path, n: usize) -> Vec<f64> {
    use hotbed::master::{Connections, System};
    let (tmp, ssd) = hotbed::ssp::open(ssp).unwrap();
    let spec = hotbed::ssp::system(&ssd, tmp.path()).unwrap();
    let list: Vec<(&str, PathBuf)> = spec
        .units
        .iter()
        .map(|u| (u.name.as_str(), PathBuf::from(&u.fmu)))
        .collect();
    let mut units = hotbed::run::open_fmus(&list).unwrap();
    for (key, v) in &spec.parameters {
        let (un, vn) = key.split_once('.').unwrap();
        let u = units.iter_mut().find(|u| u.name() == un).unwrap();
        let vr = u
            .description()
            .variable_by_name(vn)
            .unwrap()
            .value_reference;
        match v {
            toml::Value::Float(x) => u.set_real(&[vr], &[*x]).unwrap(),
            toml::Value::String(s) => u.set_string(vr, s).unwrap(),
            other => panic!("{key} = {other}"),
        }
    }
    for u in units.iter_mut() {
        u.setup(0.0, None).unwrap();
        u.enter_init().unwrap();
        u.exit_init().unwrap();
    }
    let gas = units.iter().position(|u| u.name() == "gas").unwrap();
    let vr = units[gas]
        .description()
        .variable_by_name("pressure_drop")
        .unwrap()
        .value_reference;
    let mut sys = System {
        links: Connections::by_name(&units).unwrap(),
        units,
    };
    let mut s = hotbed::master::schemes::Jacobi::new(false);
    use hotbed::master::Scheme;
    s.prepare(&mut sys).unwrap();
    (0..n)
        .map(|k| {
            s.advance(&mut sys, k as f64 * spec.step, spec.step)
                .unwrap();
            let mut v = [0.0];
            sys.units[gas].get_real(&[vr], &mut v).unwrap();
            v[0]
        })
        .collect()
}
