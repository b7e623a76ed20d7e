//! One declared coupling interface (issue 11, part 2; `hotbed::interface`): both units' model
//! descriptions carry exactly the declared coupling blocks (name, unit, description, min/max,
//! causality by direction; FMI 2.0 §2.2.7 ScalarVariable attributes), the master connects
//! exactly those, and the shared gas properties are named the same in both units and checked
//! to agree at initialisation.

mod common;

use hotbed::interface::{self, Direction, SHARED};
use hotbed::master::{CoSimUnit, Connections};
use modeldescription::{Causality, ModelDescription};

fn units() -> Vec<Box<dyn CoSimUnit>> {
    let [gas, dem] = common::tiny_fmus();
    hotbed::run::open_fmus(&[("gas", gas.clone()), ("dem", dem.clone())]).unwrap()
}

fn check_block(md: &ModelDescription, f: &interface::Field, causality: Causality, cells: usize) {
    let vars: Vec<_> = md
        .model_variables
        .iter()
        .filter(|v| v.name.starts_with(&format!("{}[", f.name)))
        .collect();
    assert_eq!(vars.len(), cells, "{}", f.name);
    for v in vars {
        let r = v.real().unwrap();
        assert_eq!(v.causality, causality, "{}", v.name);
        assert_eq!(v.description.as_deref(), Some(f.description), "{}", v.name);
        assert_eq!(
            r.unit.as_deref(),
            (!f.unit.is_empty()).then_some(f.unit),
            "{}",
            v.name
        );
        assert_eq!((r.min, r.max), (f.fmi_min(), f.fmi_max()), "{}", v.name);
        if let Some(s) = r.start {
            assert!(f.check(s).is_ok(), "{}: start {s}", v.name);
        }
    }
}

/// Every declared field is a block of one variable per cell in both units: an input of the
/// consumer and an output of the producer, with the declared unit, description and range;
/// every shared gas property is a fixed parameter of both, of the same name, unit and value.
#[test]
fn both_units_declare_exactly_the_interface() {
    let u = units();
    let (gas, dem) = (u[0].description(), u[1].description());
    let cells = common::tiny().domain.grid().cells();
    for (f, dir) in interface::fields() {
        let (to, from) = match dir {
            Direction::DemToGas => (gas, dem),
            Direction::GasToDem => (dem, gas),
        };
        check_block(to, f, Causality::Input, cells);
        check_block(from, f, Causality::Output, cells);
    }
    for s in &SHARED {
        let g = gas.variable_by_name(s.name).expect(s.name);
        let d = dem.variable_by_name(s.name).expect(s.name);
        for v in [g, d] {
            assert_eq!(v.causality, Causality::Parameter, "{}", s.name);
            assert_eq!(v.real().unwrap().unit.as_deref(), Some(s.unit));
        }
        assert_eq!(
            g.real().unwrap().start,
            d.real().unwrap().start,
            "{}",
            s.name
        );
    }
    // No input that the interface does not declare.
    for md in [gas, dem] {
        for v in md.model_variables.iter() {
            if v.causality == Causality::Input {
                let base = hotbed::master::unit::base_name(&v.name);
                assert!(
                    interface::fields().any(|(f, _)| f.name == base),
                    "{}",
                    v.name
                );
            }
        }
    }
}

/// The master's connections by name are the 13 declared fields, each from its producer to its
/// consumer.
#[test]
fn connections_by_name_are_the_declared_fields() {
    let u = units();
    let links = Connections::by_name(&u).unwrap();
    let mut got: Vec<(String, usize, usize)> = links
        .links
        .iter()
        .map(|l| (l.from_name.clone(), l.from, l.to))
        .collect();
    got.sort();
    let mut want: Vec<(String, usize, usize)> = interface::fields()
        .map(|(f, d)| match d {
            Direction::DemToGas => (f.name.to_string(), 1, 0),
            Direction::GasToDem => (f.name.to_string(), 0, 1),
        })
        .collect();
    want.sort();
    assert_eq!(got, want);
}

fn system(dir: &std::path::Path, params: &str) -> std::path::PathBuf {
    let [gas, dem] = common::tiny_fmus();
    let h = common::tiny().macro_step();
    let p = dir.join("system.toml");
    std::fs::write(
        &p,
        format!(
            "t_end = {}\nstep = {h}\nscheme = \"gauss_seidel_dem_first\"\n[[unit]]\nname = \
             \"dem\"\nfmu = \"{}\"\n[[unit]]\nname = \"gas\"\nfmu = \"{}\"\n[parameters]\n{params}",
            4.0 * h,
            dem.display(),
            gas.display()
        ),
    )
    .unwrap();
    p
}

/// A shared gas property set on one unit only is refused at initialisation, naming the
/// property, both units and both values; set alike on both, the system runs.
#[test]
fn disagreeing_shared_gas_properties_are_refused_at_initialisation() {
    let dir = tempfile::tempdir().unwrap();
    let bad = system(dir.path(), "\"gas.gas_viscosity\" = 2.0e-5\n");
    let e = hotbed::cosim::run(&bad, &dir.path().join("a"), None).unwrap_err();
    assert!(
        e.contains("gas_viscosity")
            && e.contains("dem has 0.000018")
            && e.contains("gas has 0.00002"),
        "{e}"
    );
    let good = system(
        dir.path(),
        "\"gas.gas_viscosity\" = 2.0e-5\n\"dem.gas_viscosity\" = 2.0e-5\n",
    );
    hotbed::cosim::run(&good, &dir.path().join("b"), None).unwrap();
}
