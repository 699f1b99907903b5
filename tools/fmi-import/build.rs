//! Compiles the variadic logger shim of the FMU importer.
fn main() {
    println!("cargo:rerun-if-changed=src/logger.c");
    cc::Build::new()
        .file("src/logger.c")
        .compile("prnn_master_logger");
}
