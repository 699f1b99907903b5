//! What the plants' generated modelDescription.xml declares of their outputs (shared by the plant
//! FMUs' tests).

use fmi_export::{Causality, CoSimModel};

/// The `<tag .../>` elements between `<section>` and `</section>` of `xml`, as text.
fn elements<'a>(xml: &'a str, section: &str, tag: &str) -> Vec<&'a str> {
    let open = format!("<{section}>");
    let start = xml.find(&open).unwrap_or_else(|| panic!("no {open}")) + open.len();
    let end = start
        + xml[start..]
            .find(&format!("</{section}>"))
            .expect("a closed section");
    xml[start..end]
        .split(&format!("<{tag} "))
        .skip(1)
        .map(|e| &e[..e.find("/>").expect("an empty element")])
        .collect()
}

/// FMI 2.0 `ModelStructure/Outputs` and FMI 3.0 `ModelStructure/Output` of model `M` list
/// exactly its outputs (table order), each with `dependencies=""`: no output depends directly
/// on an input. Returns the outputs' names.
pub fn assert_outputs_declare_no_dependencies<M: CoSimModel>() -> Vec<&'static str> {
    let outputs: Vec<_> = M::variables()
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .collect();
    let fmi2 = prnn_abc_xml::fmi2::model_description::<M>();
    let unknowns = elements(&fmi2, "Outputs", "Unknown");
    assert_eq!(unknowns.len(), outputs.len(), "{unknowns:?}");
    for (u, (i, v)) in unknowns.iter().zip(&outputs) {
        assert_eq!(
            u.trim(),
            format!("index=\"{}\" dependencies=\"\"", i + 1),
            "FMI 2.0 output {}",
            v.name
        );
    }
    let fmi3 = prnn_abc_xml::fmi3::model_description::<M>();
    let declared = elements(&fmi3, "ModelStructure", "Output");
    assert_eq!(declared.len(), outputs.len(), "{declared:?}");
    for (o, (_, v)) in declared.iter().zip(&outputs) {
        assert_eq!(
            o.trim(),
            format!("valueReference=\"{}\" dependencies=\"\"", v.vr),
            "FMI 3.0 output {}",
            v.name
        );
    }
    outputs.iter().map(|(_, v)| v.name).collect()
}
