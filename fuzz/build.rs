//! Compiles the variadic logger shim shared with the co-simulation master.
fn main() {
    println!("cargo:rerun-if-changed=../tools/cosim/src/import/logger.c");
    cc::Build::new()
        .file("../tools/cosim/src/import/logger.c")
        .compile("prnn_master_logger");
}
