//! Compiles the variadic logger shim shared with the co-simulation master.
fn main() {
    println!("cargo:rerun-if-changed=../tools/fmi-import/src/logger.c");
    cc::Build::new()
        .file("../tools/fmi-import/src/logger.c")
        .compile("prnn_master_logger");
}
