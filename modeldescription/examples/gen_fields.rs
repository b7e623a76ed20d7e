//! Write a modelDescription.xml with 12 coupling fields x 4800 cells (57,600 Reals), for timing
//! FMI tools on field-block units.
//!
//! `cargo run --release -p modeldescription --example gen_fields -- <flat|structured> <form> <out.xml>`
//! where form is `index` (`porosity[12]`), `ijk` (`porosity[3,1,12]`) or `underscore`
//! (`porosity_12`).

use modeldescription::*;

const NX: usize = 20;
const NY: usize = 4;
const NZ: usize = 60;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 4 {
        eprintln!("usage: gen_fields <flat|structured> <index|ijk|underscore> <out.xml>");
        std::process::exit(2);
    }
    let convention = match args[1].as_str() {
        "flat" => VariableNamingConvention::Flat,
        "structured" => VariableNamingConvention::Structured,
        other => {
            eprintln!("unknown convention {other}");
            std::process::exit(2);
        }
    };
    let name = |field: &str, cell: usize| -> String {
        let (i, j, k) = (cell % NX, (cell / NX) % NY, cell / (NX * NY));
        match args[2].as_str() {
            "index" => format!("{field}[{}]", cell + 1),
            "ijk" => format!("{field}[{},{},{}]", i + 1, j + 1, k + 1),
            _ => format!("{field}_{}", cell + 1),
        }
    };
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
    let cells = NX * NY * NZ;
    let mut md = ModelDescription::new("fields", "{00000000-0000-0000-0000-000000000001}");
    md.variable_naming_convention = convention;
    md.co_simulation = Some(CoSimulation {
        model_identifier: "fields".into(),
        can_handle_variable_communication_step_size: true,
        ..CoSimulation::default()
    });
    for (f, field) in fields.iter().enumerate() {
        for c in 0..cells {
            let vr = (f * cells + c) as u32;
            let mut v = ScalarVariable::new(
                &name(field, c),
                vr,
                VariableKind::Real(RealAttributes::default()),
            );
            if f < 6 {
                v.causality = Causality::Input;
                v.kind = VariableKind::Real(RealAttributes {
                    start: Some(0.0),
                    ..RealAttributes::default()
                });
            } else {
                v.causality = Causality::Output;
                md.model_structure
                    .outputs
                    .push(Unknown::new(vr + 1, Some(vec![])));
            }
            md.model_variables.push(v);
        }
    }
    // Outputs default to initial="calculated", so they are initial unknowns too.
    md.model_structure.initial_unknowns = md
        .expected_initial_unknowns()
        .into_iter()
        .map(|i| Unknown::new(i, Some(vec![])))
        .collect();
    if let Err(e) = std::fs::write(&args[3], md.to_xml()) {
        eprintln!("cannot write {}: {e}", args[3]);
        std::process::exit(1);
    }
}
