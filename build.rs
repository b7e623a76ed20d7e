// Builds the master's C logger shim (the FMI logger callback is C-variadic).
fn main() {
    println!("cargo:rerun-if-changed=src/master/logger.c");
    cc::Build::new()
        .file("src/master/logger.c")
        .warnings(true)
        .compile("hotbed_fmi2_logger");
}
