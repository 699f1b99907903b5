//! The generated modelDescription.xml parsed back with an independent FMI 2.0 schema reader
//! (fmi-schema) agrees with the variable table and with the project's specified defaults.

use fmi_export::{self as cosim, CoSimModel};
use fmi_schema::fmi2::{Causality, Fmi2ModelDescription, ScalarVariableElement, Variability};
use prnn_abc_fmu::PrnnAbcModel;
use std::str::FromStr;

fn parsed() -> Fmi2ModelDescription {
    let xml = prnn_abc_xml::fmi2::model_description::<PrnnAbcModel>();
    Fmi2ModelDescription::from_str(&xml).expect("fmi-schema parses the generated XML")
}

#[test]
fn parsed_xml_has_every_table_variable_with_its_reference_and_causality() {
    let md = parsed();
    assert_eq!(md.fmi_version, "2.0");
    assert_eq!(md.model_name, "PrnnAbc");
    assert_eq!(md.guid, PrnnAbcModel::guid());
    let cs = md.co_simulation.as_ref().expect("a CoSimulation element");
    assert_eq!(cs.model_identifier, "PrnnAbc");
    let table = PrnnAbcModel::variables();
    let xml_vars: Vec<_> = md.get_model_variables().collect();
    assert_eq!(xml_vars.len(), table.len());
    for (row, sv) in table.iter().zip(&xml_vars) {
        assert_eq!(sv.name, row.name);
        assert_eq!(sv.value_reference, row.vr);
        let causality = match row.causality {
            cosim::Causality::Input => Causality::Input,
            cosim::Causality::Output => Causality::Output,
            cosim::Causality::Parameter => Causality::Parameter,
            cosim::Causality::Independent => Causality::Independent,
        };
        assert_eq!(sv.causality, causality, "{}", row.name);
        let variability = match row.variability {
            cosim::Variability::Fixed => Variability::Fixed,
            cosim::Variability::Tunable => Variability::Tunable,
            cosim::Variability::Continuous => Variability::Continuous,
        };
        assert_eq!(sv.variability, Some(variability), "{}", row.name);
        assert!(sv.description.as_deref().is_some_and(|d| !d.is_empty()));
    }
}

#[test]
fn names_and_defaults_are_the_specified_ones() {
    let md = parsed();
    let real_start = |name: &str| match &md.model_variable_by_name(name).unwrap().elem {
        ScalarVariableElement::Real(r) => r.start,
        _ => panic!("{name} is not Real"),
    };
    let is_enumeration = |name: &str| {
        matches!(
            md.model_variable_by_name(name).unwrap().elem,
            ScalarVariableElement::Enumeration
        )
    };
    for input in [
        "x1",
        "x2",
        "x2_dot",
        "x1d",
        "x1d_dot",
        "x1d_ddot",
        "u_applied",
    ] {
        assert_eq!(real_start(input), Some(0.0), "{input}");
    }
    for (name, value) in [
        ("c1", 5.0),
        ("c2", 5.0),
        ("T", 1.0),
        ("R", 0.01),
        ("prnn_rate", 1000.0),
        ("u_min", -10.0),
        ("u_max", 10.0),
        ("g", 9.8),
        ("m_c", 1.0),
        ("m", 0.1),
        ("l", 0.5),
        ("rls_forgetting", 1.0),
        ("rls_p0", 100.0),
        ("rls_noise", 0.03),
        ("rls_prior_spread", 0.5),
        ("rls_identification_drift", 0.01),
        ("rls_jump_threshold", 4.0),
    ] {
        assert_eq!(real_start(name), Some(value), "{name}");
    }
    // fmi-schema reads an FMI 2.0 Enumeration element without its attributes: take the
    // declared type and start from the XML text of each variable.
    let xml = prnn_abc_xml::fmi2::model_description::<PrnnAbcModel>();
    for (name, declared_type, start) in [
        ("rls_mode", "RlsMode", 5),
        ("acceleration_source", "AccelerationSource", 0),
        ("phi_start", "PhiStart", 1),
        ("force_source", "ForceSource", 0),
    ] {
        assert!(is_enumeration(name), "{name} is an Enumeration");
        let at = xml
            .find(&format!("name=\"{name}\""))
            .unwrap_or_else(|| panic!("{name} in the XML"));
        let element = &xml[at..at + xml[at..].find("</ScalarVariable>").unwrap()];
        assert!(
            element.contains(&format!(
                "<Enumeration declaredType=\"{declared_type}\" start=\"{start}\"/>"
            )),
            "{element}"
        );
    }
    for output in [
        "u",
        "u_prnn",
        "u_qp",
        "phi",
        "S1",
        "S2",
        "V",
        "theta1_hat",
        "theta2_hat",
        "theta3_hat",
    ] {
        let sv = md.model_variable_by_name(output).unwrap();
        assert_eq!(sv.causality, Causality::Output, "{output}");
        assert_eq!(real_start(output), None, "outputs carry no start");
    }
}

#[test]
fn outputs_declare_direct_feedthrough_and_u_does_not_depend_on_x2_dot() {
    let md = parsed();
    let vars: Vec<_> = md.get_model_variables().collect();
    let name_at = |index: u32| vars[index as usize - 1].name.clone();
    let outputs: Vec<_> = md
        .model_structure
        .outputs
        .unknowns
        .iter()
        .map(|u| {
            (
                name_at(u.index),
                u.dependencies
                    .iter()
                    .map(|&d| name_at(d))
                    .collect::<Vec<_>>(),
            )
        })
        .collect();
    let mut seen = 0;
    for (output, deps) in &outputs {
        assert_eq!(
            vars.iter().find(|v| &v.name == output).unwrap().causality,
            Causality::Output
        );
        match output.as_str() {
            "u" | "u_prnn" | "u_qp" => {
                assert_eq!(*deps, ["x1", "x2", "x1d", "x1d_dot", "x1d_ddot"]);
                seen += 1;
            }
            "S1" => assert_eq!(*deps, ["x1", "x1d"]),
            "phi" | "theta1_hat" | "theta2_hat" | "theta3_hat" | "d_hat" => {
                assert!(deps.is_empty())
            }
            _ => assert!(!deps.iter().any(|d| d == "x2_dot")),
        }
    }
    assert_eq!(seen, 3);
    let initial: Vec<_> = md
        .model_structure
        .initial_unknowns
        .unknowns
        .iter()
        .map(|u| name_at(u.index))
        .collect();
    let output_names: Vec<_> = outputs.iter().map(|(n, _)| n.clone()).collect();
    assert_eq!(initial, output_names);
    assert_eq!(output_names.len(), 11);
}
