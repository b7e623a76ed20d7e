//! A generated description the size of a field-block unit (12 fields x 5000 cells = 60,000
//! variables) round-trips; parse and write times are printed, not asserted.

use modeldescription::*;
use std::time::Instant;

/// 12 coupling fields of `cells` Reals each; the first half inputs, the rest outputs that
/// depend on nothing (dependencies=""), every fourth output on everything (absent).
fn generated(cells: usize) -> ModelDescription {
    let fields = [
        "porosity",
        "beta",
        "alpha_x",
        "alpha_y",
        "alpha_z",
        "heat_source",
        "u_gas_x",
        "u_gas_y",
        "u_gas_z",
        "p_gas",
        "T_gas",
        "rho_gas",
    ];
    let mut md = ModelDescription::new("big", "{big}");
    md.variable_naming_convention = VariableNamingConvention::Structured;
    md.co_simulation = Some(CoSimulation {
        model_identifier: "big".into(),
        can_handle_variable_communication_step_size: true,
        ..CoSimulation::default()
    });
    md.unit_definitions.push(Unit {
        name: "Pa".into(),
        base_unit: Some(BaseUnit {
            kg: 1,
            m: -1,
            s: -2,
            ..BaseUnit::default()
        }),
        display_units: vec![],
    });
    for (f, field) in fields.iter().enumerate() {
        for c in 0..cells {
            let vr = (f * cells + c) as u32;
            let mut v = ScalarVariable::new(
                &format!("{field}[{}]", c + 1),
                vr,
                VariableKind::Real(RealAttributes {
                    unit: Some("Pa".into()),
                    // Irregular values so number formatting is exercised, not just "0".
                    start: Some(1e5 + (vr as f64) / 7.0),
                    ..RealAttributes::default()
                }),
            );
            if f < 6 {
                v.causality = Causality::Input;
            } else {
                v.causality = Causality::Output;
                let deps = (c % 4 != 0).then(Vec::new);
                md.model_structure.outputs.push(Unknown::new(vr + 1, deps));
            }
            md.model_variables.push(v);
        }
    }
    md
}

#[test]
fn sixty_thousand_variables_round_trip() {
    let md = generated(5000);
    assert_eq!(md.model_variables.len(), 60_000);

    let t0 = Instant::now();
    let xml = md.to_xml();
    let t_write = t0.elapsed();
    let t0 = Instant::now();
    let back = ModelDescription::from_xml(&xml).unwrap();
    let t_parse = t0.elapsed();
    println!(
        "60,000 variables: {:.1} MB, write {:.1} ms, parse+validate {:.1} ms",
        xml.len() as f64 / 1e6,
        t_write.as_secs_f64() * 1e3,
        t_parse.as_secs_f64() * 1e3
    );
    assert_eq!(back, md);
    assert_eq!(back.real_vrs().len(), 60_000);
    let outputs = &back.model_structure.outputs;
    assert_eq!(outputs.len(), 30_000);
    assert_eq!(outputs[0].dependencies, None);
    assert_eq!(outputs[1].dependencies, Some(vec![]));
}
