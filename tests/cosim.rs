//! The generic master: FMUs connected by a system file.

mod common;

#[test]
fn system_file_with_explicit_connections_runs() {
    let [gas, dem] = common::tiny_fmus();
    let dir = tempfile::tempdir().unwrap();
    let links: String = ["u_gas_x", "u_gas_y", "u_gas_z", "p_gas", "T_gas", "rho_gas"]
        .iter()
        .map(|n| format!("[[connection]]\nfrom = \"gas.{n}\"\nto = \"dem.{n}\"\n"))
        .chain(
            [
                "porosity",
                "beta",
                "alpha_x",
                "alpha_y",
                "alpha_z",
                "heat_source",
                "heat_coeff",
            ]
            .iter()
            .map(|n| format!("[[connection]]\nfrom = \"dem.{n}\"\nto = \"gas.{n}\"\n")),
        )
        .collect();
    let text = format!(
        "t_end = 2.5e-4\nstep = 2.5e-5\nscheme = \"gauss_seidel\"\n\
         [[unit]]\nname = \"dem\"\nfmu = \"{}\"\n[[unit]]\nname = \"gas\"\nfmu = \"{}\"\n{links}\
         [parameters]\n\"dem.vtk_interval\" = 0.0\n",
        dem.display(),
        gas.display()
    );
    let sys = dir.path().join("system.toml");
    std::fs::write(&sys, text).unwrap();
    let csv = hotbed::cosim::run(&sys, dir.path(), None).unwrap();
    let text = std::fs::read_to_string(csv).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines.len(), 1 + 11, "header + t = 0 + 10 steps");
    assert!(
        lines[0].contains("dem.mean_particle_temperature") && lines[0].contains("gas.gas_mass")
    );
    // A wrong variable in a connection is named.
    let bad = std::fs::read_to_string(&sys).unwrap().replacen(
        "from = \"gas.T_gas\"",
        "from = \"gas.T_gass\"",
        1,
    );
    std::fs::write(&sys, bad).unwrap();
    let e = hotbed::cosim::run(&sys, dir.path(), None).unwrap_err();
    assert!(e.contains("system.toml") && e.contains("T_gass"), "{e}");
}
