//! Read a realistic hand-written description, check every kind of content came through,
//! write it and read it back identically.

use modeldescription::*;

const REALISTIC: &str = include_str!("realistic.xml");

#[test]
fn realistic_reads_every_part() {
    let md = ModelDescription::from_xml(REALISTIC).unwrap();
    assert_eq!(md.fmi_version, "2.0");
    assert_eq!(md.model_name, "hotbed.gas");
    assert_eq!(
        md.description.as_deref(),
        Some("Gas phase & \"energy\" <CFD>")
    );
    assert_eq!(
        md.variable_naming_convention,
        VariableNamingConvention::Structured
    );
    assert_eq!(md.number_of_event_indicators, Some(0));
    assert!(
        md.model_exchange
            .as_ref()
            .unwrap()
            .completed_integrator_step_not_needed
    );

    let cs = md.co_simulation.as_ref().unwrap();
    assert_eq!(cs.model_identifier, "gas");
    assert!(cs.can_handle_variable_communication_step_size);
    assert!(cs.can_not_use_memory_management_functions);
    assert!(cs.can_get_and_set_fmu_state && cs.can_serialize_fmu_state);
    assert!(!cs.can_interpolate_inputs && !cs.provides_directional_derivative);
    assert_eq!(cs.source_files, vec!["gas.c".to_string()]);

    assert_eq!(md.unit_definitions.len(), 5);
    let k = &md.unit_definitions[0];
    assert_eq!(k.base_unit.as_ref().unwrap().k, 1);
    assert_eq!(k.display_units[0].offset, -273.15);
    let mm = md.unit_definitions[3].base_unit.as_ref().unwrap();
    assert_eq!((mm.m, mm.factor, mm.offset), (1, 0.001, 0.0));
    assert_eq!(md.unit_definitions[2].base_unit.as_ref().unwrap().kg, 1);
    assert!(md.unit_definitions[4].base_unit.is_none());

    assert_eq!(md.type_definitions.len(), 2);
    match &md.type_definitions[1].kind {
        VariableKind::Enumeration(e) => assert_eq!(e.items[1].value, 2),
        k => panic!("expected enumeration, got {k:?}"),
    }
    assert_eq!(md.log_categories[1].name, "logError");
    let de = md.default_experiment.as_ref().unwrap();
    assert_eq!((de.stop_time, de.step_size), (Some(1.5), Some(5e-5)));
    assert_eq!(
        md.vendor_annotations[0].content,
        r#"<grid nx="4" ny="1" nz="8"><cell/></grid>"#
    );

    assert_eq!(md.model_variables.len(), 11);
    let por = md.variable_by_name("porosity[1]").unwrap();
    assert_eq!(por.causality, Causality::Input);
    assert_eq!(por.can_handle_multiple_set_per_time_instant, Some(false));
    assert_eq!(por.annotations.len(), 2);
    assert_eq!(por.annotations[1].content, "");
    let r = por.real().unwrap();
    assert_eq!((r.min, r.max, r.start), (Some(0.0), Some(1.0), Some(1.0)));
    // Defaults: causality local, variability continuous.
    let h = md.variable_by_name("h").unwrap();
    assert_eq!(
        (h.causality, h.variability, h.initial),
        (
            Causality::Local,
            Variability::Continuous,
            Some(Initial::Exact)
        )
    );
    assert_eq!(h.real().unwrap().start, Some(1e-300));
    let dh = md.variable_by_name("der(h)").unwrap().real().unwrap();
    assert_eq!(dh.derivative, Some(9));
    assert_eq!(dh.start, Some(-f64::MAX));
    let scene = md.variable_by_name("scene").unwrap();
    assert_eq!(
        scene.kind,
        VariableKind::String(StringAttributes {
            declared_type: None,
            start: Some("scenes/bubble\ttab.toml".into())
        })
    );
    // Value references are per base type; Enumeration shares Integer's space.
    assert_eq!(md.real_vrs(), vec![0, 1, 2, 3, 4, 5, 6]);
    assert_eq!(md.integer_vrs(), vec![0, 1]);
    assert_eq!(md.boolean_vrs(), vec![0]);
    assert_eq!(md.string_vrs(), vec![0]);
    assert_eq!(
        md.variable_by_vr(BaseType::Integer, 1).unwrap().name,
        "regime"
    );
    assert_eq!(md.output_indices(), vec![3, 8, 11]);
    // T_gas[1] is initial="exact"; regime (discrete) and mass_balance default to calculated.
    assert_eq!(md.expected_initial_unknowns(), vec![8, 11]);
    assert_eq!(
        md.variable_by_name("nx").unwrap().effective_initial(),
        Some(Initial::Exact)
    );
    assert_eq!(por.effective_initial(), None);
    assert_eq!(md.inputs().count(), 2);
    assert_eq!(md.parameters().count(), 3);

    // dependencies="" (nothing) and absent (everything) stay distinct.
    let out = &md.model_structure.outputs;
    assert_eq!(out[0].dependencies, Some(vec![2, 4]));
    assert_eq!(
        out[0].dependencies_kind,
        Some(vec![DependencyKind::Dependent, DependencyKind::Constant])
    );
    assert_eq!(out[1].dependencies, Some(vec![]));
    assert_eq!(out[2].dependencies, None);
    assert_eq!(
        md.model_structure.derivatives[0].dependencies,
        Some(vec![9])
    );
    let init = &md.model_structure.initial_unknowns;
    assert_eq!(
        (
            init[0].dependencies.clone(),
            init[0].dependencies_kind.clone()
        ),
        (Some(vec![]), Some(vec![]))
    );
    assert_eq!(init[1].dependencies, None);
}

#[test]
fn realistic_round_trips() {
    let md = ModelDescription::from_xml(REALISTIC).unwrap();
    let xml = md.to_xml();
    assert!(xml.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription "));
    let back = ModelDescription::from_xml(&xml).unwrap();
    assert_eq!(back, md);
    // The empty dependency list is written back as an attribute, the absent one is not.
    assert!(xml.contains(r#"<Unknown index="8" dependencies=""/>"#));
    assert!(xml.contains(r#"<Unknown index="11"/>"#));
    // Writing is deterministic: a second round gives the same text.
    assert_eq!(back.to_xml(), xml);
}

#[test]
fn built_in_code_round_trips_and_validates() {
    let mut md = ModelDescription::new("dem", "{0}");
    md.co_simulation = Some(CoSimulation {
        model_identifier: "dem".into(),
        max_output_derivative_order: 1,
        ..CoSimulation::default()
    });
    let mut v = ScalarVariable::new(
        "odd \"name\"\n<&>",
        7,
        VariableKind::Real(RealAttributes {
            start: Some(0.1 + 0.2),
            min: Some(f64::NEG_INFINITY),
            max: Some(1e300),
            nominal: Some(3e-7),
            ..RealAttributes::default()
        }),
    );
    v.causality = Causality::Output;
    md.model_variables.push(v);
    md.model_structure
        .outputs
        .push(Unknown::new(1, Some(vec![])));
    md.validate().unwrap();
    let back = ModelDescription::from_xml(&md.to_xml()).unwrap();
    assert_eq!(back, md);

    // And validate() catches what the reader rejects.
    md.model_structure.outputs.push(Unknown::new(2, None));
    let err = md.validate().unwrap_err().to_string();
    assert!(
        err.contains("in <Unknown>") && err.contains("index=\"2\""),
        "{err}"
    );
}

#[test]
fn from_file_reads_and_names_missing_file() {
    let dir = std::env::temp_dir().join(format!("md-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("modelDescription.xml");
    std::fs::write(&path, REALISTIC).unwrap();
    let md = ModelDescription::from_file(&path).unwrap();
    assert_eq!(md.model_variables.len(), 11);
    std::fs::remove_dir_all(&dir).unwrap();
    let err = ModelDescription::from_file(&path).unwrap_err().to_string();
    assert!(err.contains("modelDescription.xml"), "{err}");
}
