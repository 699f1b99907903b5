//! Prints the parameter table of PrnnAbc's README (fmu/prnn-abc-fmu/README.md), generated from the variable table.
fn main() {
    print!(
        "{}",
        prnn_abc_xml::documentation::parameter_table_markdown::<prnn_abc_fmu::PrnnAbcModel>()
    );
}
