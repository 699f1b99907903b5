//! The FMI 2.0 flavour of modelDescription.xml.

use crate::{
    causality_name, type_definitions_of, units_of, variability_name, DefaultExperiment,
    Enumeration, LogCategories, UnitDefinitions,
};
use fmi_export::{Causality, CoSimModel, VarType};
use serde::Serialize;

#[derive(Serialize)]
#[serde(rename = "fmiModelDescription")]
struct ModelDescription {
    #[serde(rename = "@fmiVersion")]
    fmi_version: &'static str,
    #[serde(rename = "@modelName")]
    model_name: &'static str,
    #[serde(rename = "@guid")]
    guid: String,
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "@generationTool")]
    generation_tool: String,
    #[serde(rename = "@variableNamingConvention")]
    naming: &'static str,
    #[serde(rename = "@numberOfEventIndicators")]
    event_indicators: u32,
    #[serde(rename = "CoSimulation")]
    co_simulation: CoSimulation,
    #[serde(rename = "UnitDefinitions")]
    units: UnitDefinitions,
    #[serde(rename = "TypeDefinitions", skip_serializing_if = "Option::is_none")]
    types: Option<TypeDefinitions>,
    #[serde(rename = "LogCategories")]
    log_categories: LogCategories,
    #[serde(rename = "DefaultExperiment")]
    default_experiment: DefaultExperiment,
    #[serde(rename = "ModelVariables")]
    variables: ModelVariables,
    #[serde(rename = "ModelStructure")]
    structure: ModelStructure,
}

#[derive(Serialize)]
struct CoSimulation {
    #[serde(rename = "@modelIdentifier")]
    model_identifier: &'static str,
    #[serde(rename = "@needsExecutionTool")]
    needs_execution_tool: bool,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    variable_step: bool,
    #[serde(rename = "@canInterpolateInputs")]
    interpolate_inputs: bool,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    max_output_derivative_order: u32,
    #[serde(rename = "@canRunAsynchronuously")]
    asynchronous: bool,
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    once_per_process: bool,
    #[serde(rename = "@canNotUseMemoryManagementFunctions")]
    no_memory_functions: bool,
    #[serde(rename = "@canGetAndSetFMUstate")]
    get_set_state: bool,
    #[serde(rename = "@canSerializeFMUstate")]
    serialize_state: bool,
    #[serde(rename = "@providesDirectionalDerivative")]
    directional_derivative: bool,
}

#[derive(Serialize)]
struct TypeDefinitions {
    #[serde(rename = "SimpleType")]
    types: Vec<SimpleType>,
}

#[derive(Serialize)]
struct SimpleType {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "Enumeration")]
    enumeration: Enumeration,
}

#[derive(Serialize)]
struct ModelVariables {
    #[serde(rename = "ScalarVariable")]
    variables: Vec<ScalarVariable>,
}

#[derive(Serialize)]
struct ScalarVariable {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@valueReference")]
    value_reference: u32,
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "@causality")]
    causality: &'static str,
    #[serde(rename = "@variability")]
    variability: &'static str,
    #[serde(rename = "$value")]
    value: TypedValue,
}

#[derive(Serialize)]
enum TypedValue {
    Real {
        #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
        unit: Option<&'static str>,
        #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
        min: Option<f64>,
        #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
        max: Option<f64>,
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<f64>,
    },
    Integer {
        #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
        min: Option<i32>,
        #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
        max: Option<i32>,
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<i32>,
    },
    Enumeration {
        #[serde(rename = "@declaredType")]
        declared_type: &'static str,
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<i32>,
    },
}

#[derive(Serialize)]
struct ModelStructure {
    #[serde(rename = "Outputs")]
    outputs: Unknowns,
    #[serde(rename = "InitialUnknowns")]
    initial_unknowns: Unknowns,
}

#[derive(Serialize)]
struct Unknowns {
    #[serde(rename = "Unknown")]
    unknowns: Vec<Unknown>,
}

#[derive(Serialize)]
struct Unknown {
    #[serde(rename = "@index")]
    index: usize,
    #[serde(rename = "@dependencies", skip_serializing_if = "Option::is_none")]
    dependencies: Option<String>,
}

/// The FMI 2.0 modelDescription.xml of model `M` as a UTF-8 string.
///
/// Rules of FMI 2.0 it follows: enumerations are `SimpleType`s of `TypeDefinitions`, set and
/// got as Integer; inputs carry a start value and no `initial` attribute; parameters
/// carry their start value (`initial` defaults to exact); outputs carry no start (`initial`
/// defaults to calculated); `ModelStructure/Outputs` lists every output with the 1-based indices
/// of the inputs it depends on directly (FMI 2.0 counts only inputs among the knowns); `InitialUnknowns` lists exactly the outputs.
pub fn model_description<M: CoSimModel>() -> String {
    let vars = M::variables();
    let index_of = |name: &str| {
        vars.iter()
            .position(|v| v.name == name)
            .map(|i| i + 1)
            .unwrap_or_else(|| panic!("dependency {name} is not in the variable table"))
    };
    let variables = vars
        .iter()
        .map(|v| {
            let start = M::start_value(v);
            let value = match v.var_type {
                VarType::Real => TypedValue::Real {
                    unit: v.unit,
                    min: v.min,
                    max: v.max,
                    start,
                },
                VarType::Integer => TypedValue::Integer {
                    min: v.min.map(|x| x as i32),
                    max: v.max.map(|x| x as i32),
                    start: start.map(|x| x as i32),
                },
                VarType::Enumeration(e) => TypedValue::Enumeration {
                    declared_type: e.name,
                    start: start.map(|x| x as i32),
                },
            };
            ScalarVariable {
                name: v.name,
                value_reference: v.vr,
                description: v.description,
                causality: causality_name(v.causality),
                variability: variability_name(v.variability),
                value,
            }
        })
        .collect();
    let outputs: Vec<usize> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == Causality::Output)
        .map(|(i, _)| i + 1)
        .collect();
    let output_unknowns = outputs
        .iter()
        .map(|&i| {
            let mut deps: Vec<usize> = M::output_dependencies(&vars[i - 1], true)
                .iter()
                .map(|d| index_of(d.name))
                .collect();
            deps.sort_unstable();
            let deps = deps
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(" ");
            Unknown {
                index: i,
                dependencies: Some(deps),
            }
        })
        .collect();
    let md = ModelDescription {
        fmi_version: "2.0",
        model_name: M::INFO.model_identifier,
        guid: M::guid().to_owned(),
        description: M::INFO.description,
        generation_tool: crate::generation_tool(),
        naming: "flat",
        event_indicators: 0,
        co_simulation: CoSimulation {
            model_identifier: M::INFO.model_identifier,
            needs_execution_tool: false,
            variable_step: true,
            interpolate_inputs: false,
            max_output_derivative_order: 0,
            asynchronous: false,
            once_per_process: false,
            no_memory_functions: true,
            get_set_state: true,
            serialize_state: true,
            directional_derivative: false,
        },
        units: units_of::<M>(),
        types: {
            let types: Vec<_> = type_definitions_of::<M>()
                .into_iter()
                .map(|(e, enumeration)| SimpleType {
                    name: e.name,
                    enumeration,
                })
                .collect();
            (!types.is_empty()).then_some(TypeDefinitions { types })
        },
        log_categories: LogCategories::all(),
        default_experiment: DefaultExperiment::of::<M>(),
        variables: ModelVariables { variables },
        structure: ModelStructure {
            outputs: Unknowns {
                unknowns: output_unknowns,
            },
            initial_unknowns: Unknowns {
                unknowns: outputs
                    .iter()
                    .map(|&index| Unknown {
                        index,
                        dependencies: None,
                    })
                    .collect(),
            },
        },
    };
    crate::to_xml(&md)
}
