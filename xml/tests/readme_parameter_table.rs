//! The PrnnAbc README's parameter table (`fmu/prnn-abc-fmu/README.md`) is the one generated from
//! the variable table, so its ranges and defaults are the ones the FMU declares and enforces.

use prnn_abc_fmu::PrnnAbcModel;

#[test]
fn readme_carries_the_generated_parameter_table() {
    let readme = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../fmu/prnn-abc-fmu/README.md"
    ))
    .expect("fmu/prnn-abc-fmu/README.md");
    let begin = "<!-- parameter table: begin -->\n";
    let end = "<!-- parameter table: end -->";
    let start = readme.find(begin).expect("the table's begin marker") + begin.len();
    let stop = readme[start..].find(end).expect("the table's end marker") + start;
    let generated = prnn_abc_xml::documentation::parameter_table_markdown::<PrnnAbcModel>();
    assert_eq!(
        &readme[start..stop],
        generated,
        "regenerate it: cargo run -p prnn-abc-xml --example parameter-table"
    );
}
