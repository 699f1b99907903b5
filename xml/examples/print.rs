//! Prints the modelDescription.xml of PrnnAbc.
fn main() {
    print!(
        "{}",
        prnn_abc_xml::model_description::<prnn_abc::prnn_fmu::PrnnAbcModel>()
    );
}
