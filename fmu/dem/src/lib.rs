fmi2_shell::export_fmi2!(hotbed_dem::DemUnit);
