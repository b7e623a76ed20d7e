// Builds the master's C logger shim (the FMI logger callback is C-variadic).
fn main() {
    println!("cargo:rerun-if-changed=src/logger.c");
    cc::Build::new()
        .file("src/logger.c")
        .warnings(true)
        .compile("hotbed_fmi2_logger");
}
