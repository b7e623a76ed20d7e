//! VarTable: value references, naming, validation, GUID and the generated model description.
mod common;

use common::*;
use fmi2_shell::{
    model_description_xml, BaseType, Causality, Experiment, Log, ModelInfo, NamingConvention, Unit,
    VarSpec, VarTable, VarType, Variability,
};
use modeldescription as md;

#[test]
fn value_references_are_consecutive_per_type_in_table_order() {
    let t = table();
    let m = t.vr_map();
    assert_eq!(m.count(BaseType::Real), 2 * N as u32 + 2);
    assert_eq!(m.count(BaseType::Integer), 1);
    assert_eq!(m.count(BaseType::Boolean), 2);
    assert_eq!(m.count(BaseType::String), 1);
    for base in BaseType::ALL {
        for vr in 0..m.count(base) {
            let (var, k) = m.lookup(base, vr).unwrap();
            assert_eq!(t.vars[var].ty.base(), base);
            assert!(k < t.vars[var].len);
            assert_eq!(t.value_reference(var) + k as u32, vr);
        }
        assert_eq!(m.lookup(base, m.count(base)), None);
        assert_eq!(m.lookup(base, u32::MAX), None);
    }
    assert_eq!(m.lookup(BaseType::Real, 999), Some((X, 999)));
    assert_eq!(m.lookup(BaseType::Real, 1000), Some((U, 0)));
    assert_eq!(m.lookup(BaseType::Real, 2001), Some((GAIN, 0)));
    assert_eq!(m.lookup(BaseType::Boolean, 1), Some((PANIC, 0)));
}

#[test]
fn element_names_under_both_conventions() {
    let t = table();
    let (f, s) = (NamingConvention::Flat, NamingConvention::Structured);
    assert_eq!(t.element_name(X, 0, f), "x[0]");
    assert_eq!(t.element_name(X, 999, s), "x[1000]");
    assert_eq!(t.element_name(K, 0, s), "k");
    for conv in [f, s] {
        for k in [0, 1, 500, 999] {
            let name = t.element_name(U, k, conv);
            assert_eq!(t.find_element(&name, conv), Some((U, k)), "{name}");
        }
        assert_eq!(t.find_element("gain", conv), Some((GAIN, 0)));
        assert_eq!(t.find_element("nope", conv), None);
    }
    assert_eq!(t.find_element("x[1000]", f), None);
    assert_eq!(t.find_element("x[0]", s), None);
}

#[test]
fn validation_names_the_offending_variable() {
    let ok = table();
    assert_eq!(ok.validate(), Ok(()));
    let bad = |edit: &dyn Fn(&mut Vec<VarSpec>), needle: &str| {
        let mut v = table().vars;
        edit(&mut v);
        let e = VarTable::new(v).validate().unwrap_err();
        assert!(e.contains(needle), "{e} should mention {needle}");
    };
    bad(&|v| v.push(v[K].clone()), "\"k\" is declared twice");
    bad(
        &|v| {
            v[U].ty = VarType::Real {
                start: None,
                starts: None,
                unit: None,
                min: None,
                max: None,
                nominal: None,
            }
        },
        "\"u\"",
    );
    bad(&|v| v[LABEL].len = 3, "String variable \"label\"");
    bad(
        &|v| v[STEPS].variability = Variability::Continuous,
        "\"steps\": only Real",
    );
    bad(
        &|v| v[K].variability = Variability::Discrete,
        "\"k\": causality Parameter",
    );
    bad(&|v| v[X].len = 0, "\"x\" has len 0");
    bad(&|v| v[X].name = "x[1]".into(), "reserved character");
    bad(
        &|v| {
            v[X].causality = Causality::CalculatedParameter;
            v[X].variability = Variability::Fixed;
            v[X].ty = VarType::Real {
                start: Some(1.0),
                starts: None,
                unit: None,
                min: None,
                max: None,
                nominal: None,
            };
        },
        "calculated parameter \"x\"",
    );
}

#[test]
fn guid_is_a_deterministic_function_of_table_and_scene() {
    let t = table();
    let g = t.guid("scene A");
    assert_eq!(g, table().guid("scene A"));
    assert_eq!(g.len(), 38);
    assert!(g.starts_with('{') && g.ends_with('}'));
    assert_eq!(g.matches('-').count(), 4);
    assert_ne!(g, t.guid("scene B"));
    assert_ne!(t.guid(""), g);
    let mut t2 = table();
    t2.vars[K].ty = VarType::Real {
        start: Some(1.5),
        starts: None,
        unit: Some("1/s".into()),
        min: None,
        max: None,
        nominal: None,
    };
    assert_ne!(t2.guid("scene A"), g);
    let unit = TestUnit::instantiate(None, &Log::silent()).unwrap();
    assert_eq!(unit.guid(), t.guid("scene: test"));
}

#[test]
fn model_description_parses_back_with_the_right_structure() {
    let unit = TestUnit::instantiate(None, &Log::silent()).unwrap();
    let exp = Experiment {
        start_time: Some(0.0),
        stop_time: Some(2.0),
        tolerance: None,
        step_size: Some(1e-3),
    };
    let xml = model_description_xml(&unit, "ShellTest", "test unit", Some(exp.clone()));
    let d = md::ModelDescription::from_xml(&xml).expect("generated XML must parse");
    assert_eq!(d.guid, unit.guid());
    assert_eq!(d.model_name, "ShellTest");
    let cs = d.co_simulation.as_ref().unwrap();
    assert_eq!(cs.model_identifier, "shell_test");
    assert!(cs.can_get_and_set_fmu_state && cs.can_serialize_fmu_state);
    assert!(cs.can_handle_variable_communication_step_size);
    assert!(!cs.can_be_instantiated_only_once_per_process);
    assert_eq!(d.log_categories.len(), 10);
    assert_eq!(d.default_experiment, Some(exp));
    // One ScalarVariable per element; VRs match the shell's map.
    assert_eq!(d.model_variables.len(), 2 * N + 6);
    assert_eq!(d.real_vrs(), (0..2 * N as u32 + 2).collect::<Vec<_>>());
    assert_eq!(d.integer_vrs(), vec![0]);
    assert_eq!(d.boolean_vrs(), vec![0, 1]);
    assert_eq!(d.string_vrs(), vec![0]);
    let x5 = d.variable_by_name("x[5]").unwrap();
    assert_eq!(
        (x5.value_reference, x5.causality),
        (5, md::Causality::Output)
    );
    assert_eq!(x5.initial, Some(md::Initial::Calculated));
    assert_eq!(x5.real().unwrap().start, None);
    let u0 = d.variable_by_name("u[0]").unwrap();
    assert_eq!((u0.value_reference, u0.initial), (N as u32, None));
    assert_eq!(u0.real().unwrap().start, Some(0.0));
    let k = d.variable_by_name("k").unwrap();
    assert_eq!(
        (k.initial, k.variability),
        (Some(md::Initial::Exact), md::Variability::Fixed)
    );
    assert_eq!(k.real().unwrap().unit.as_deref(), Some("1/s"));
    let label = d.variable_by_name("label").unwrap();
    assert_eq!(
        label.kind,
        md::VariableKind::String(md::StringAttributes {
            declared_type: None,
            start: Some("hello".into())
        })
    );
    // Outputs: every x element and steps, no direct feedthrough.
    assert_eq!(
        d.model_structure
            .outputs
            .iter()
            .map(|u| u.index)
            .collect::<Vec<_>>(),
        d.output_indices()
    );
    assert_eq!(d.model_structure.outputs.len(), N + 1);
    assert!(d
        .model_structure
        .outputs
        .iter()
        .all(|u| u.dependencies == Some(vec![])));
    assert_eq!(d.model_structure.initial_unknowns.len(), N + 1);
    assert_eq!(
        d.model_structure
            .initial_unknowns
            .iter()
            .map(|u| u.index)
            .collect::<Vec<_>>(),
        d.expected_initial_unknowns()
    );
    assert!(d
        .model_structure
        .initial_unknowns
        .iter()
        .all(|u| u.dependencies == Some(vec![])));
    // Units with their SI decomposition.
    let unit_of = |n: &str| {
        d.unit_definitions
            .iter()
            .find(|u| u.name == n)
            .unwrap()
            .base_unit
            .clone()
            .unwrap()
    };
    assert_eq!(d.unit_definitions.len(), 3);
    assert_eq!((unit_of("m/s").m, unit_of("m/s").s), (1, -1));
    assert_eq!(unit_of("1/s").s, -1);
}

#[test]
fn structured_naming_is_declared() {
    let t = table();
    let d = t.model_description_with(&ModelInfo {
        model_name: "m".into(),
        model_identifier: "m".into(),
        guid: t.guid(""),
        naming: NamingConvention::Structured,
        ..ModelInfo::default()
    });
    let d = md::ModelDescription::from_xml(&d.to_xml()).unwrap();
    assert_eq!(
        d.variable_naming_convention,
        md::VariableNamingConvention::Structured
    );
    assert!(d.variable_by_name("x[1000]").is_some());
    assert!(d.variable_by_name("x[0]").is_none());
}

/// FMI 2.0 section 2.2.7 (ScalarVariable `start`): a block may start each element at its own
/// value; every element's ScalarVariable carries its own start, and a wrong count or a
/// non-finite start is refused naming the variable.
#[test]
fn per_element_start_values() {
    let starts: Vec<f64> = (0..N).map(|k| 0.5 + k as f64 * 1e-3).collect();
    let mut t = table();
    t.vars[U] = VarSpec::real_block(
        "u",
        "input block",
        Causality::Input,
        Variability::Continuous,
        starts.clone(),
        "m/s",
    );
    assert_eq!(t.validate(), Ok(()));
    assert_eq!(t.vars[U].real_start(7), Some(starts[7]));
    let d = t.model_description("m", "m", &t.guid(""), "", None);
    let d = md::ModelDescription::from_xml(&d.to_xml()).unwrap();
    for k in [0, 1, 500, N - 1] {
        let v = d.variable_by_name(&format!("u[{k}]")).unwrap();
        assert_eq!(v.real().unwrap().start, Some(starts[k]), "u[{k}]");
    }
    assert_ne!(t.guid(""), table().guid(""));
    let mut short = t.clone();
    short.vars[U] = VarSpec::real_block(
        "u",
        "",
        Causality::Input,
        Variability::Continuous,
        starts[1..].to_vec(),
        "",
    );
    short.vars[U].len = N;
    let e = short.validate().unwrap_err();
    assert!(e.contains("\"u\"") && e.contains("start values"), "{e}");
    let mut nan = starts;
    nan[3] = f64::NAN;
    t.vars[U] = VarSpec::real_block("u", "", Causality::Input, Variability::Continuous, nan, "");
    let e = t.validate().unwrap_err();
    assert!(e.contains("element 3"), "{e}");
}
