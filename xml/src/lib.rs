//! The FMI 2.0 `modelDescription.xml` of a [`CoSimModel`], generated from its variable table with
//! serde and quick-xml, so that the XML and the get/set dispatch cannot drift apart.
#![warn(missing_docs)]

pub mod documentation;

use prnn_abc::cosim::{Causality, CoSimModel, VarType, Variability, LOG_CATEGORIES};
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
struct UnitDefinitions {
    #[serde(rename = "Unit")]
    units: Vec<Unit>,
}

#[derive(Serialize)]
struct Unit {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "BaseUnit", skip_serializing_if = "Option::is_none")]
    base: Option<BaseUnit>,
}

#[derive(Serialize)]
struct BaseUnit {
    #[serde(rename = "@kg", skip_serializing_if = "is_zero")]
    kg: i32,
    #[serde(rename = "@m", skip_serializing_if = "is_zero")]
    m: i32,
    #[serde(rename = "@s", skip_serializing_if = "is_zero")]
    s: i32,
    #[serde(rename = "@rad", skip_serializing_if = "is_zero")]
    rad: i32,
}

fn is_zero(v: &i32) -> bool {
    *v == 0
}

#[derive(Serialize)]
struct LogCategories {
    #[serde(rename = "Category")]
    categories: Vec<Category>,
}

#[derive(Serialize)]
struct Category {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "@description")]
    description: &'static str,
}

#[derive(Serialize)]
struct DefaultExperiment {
    #[serde(rename = "@startTime")]
    start_time: f64,
    #[serde(rename = "@stopTime")]
    stop_time: f64,
    #[serde(rename = "@stepSize")]
    step_size: f64,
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

fn causality_name(c: Causality) -> &'static str {
    match c {
        Causality::Parameter => "parameter",
        Causality::Input => "input",
        Causality::Output => "output",
    }
}

fn variability_name(v: Variability) -> &'static str {
    match v {
        Variability::Fixed => "fixed",
        Variability::Tunable => "tunable",
        Variability::Continuous => "continuous",
    }
}

/// The modelDescription.xml of model `M` as a UTF-8 string.
///
/// Rules of FMI 2.0 it follows: inputs carry a start value and no `initial` attribute; parameters
/// carry their start value (`initial` defaults to exact); outputs carry no start (`initial`
/// defaults to calculated); `ModelStructure/Outputs` lists every output with the 1-based indices
/// of the inputs it depends on directly; `InitialUnknowns` lists exactly the outputs.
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
            let deps = vars[i - 1]
                .depends_on
                .iter()
                .map(|name| index_of(name).to_string())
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
        guid: M::guid(),
        description: M::INFO.description,
        generation_tool: format!("prnn-abc-xml {}", env!("CARGO_PKG_VERSION")),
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
        units: UnitDefinitions {
            units: M::units()
                .iter()
                .map(|u| Unit {
                    name: u.name,
                    base: (u.kg != 0 || u.m != 0 || u.s != 0 || u.rad != 0).then_some(BaseUnit {
                        kg: u.kg,
                        m: u.m,
                        s: u.s,
                        rad: u.rad,
                    }),
                })
                .collect(),
        },
        log_categories: LogCategories {
            categories: LOG_CATEGORIES
                .iter()
                .map(|c| Category {
                    name: c.name,
                    description: c.description,
                })
                .collect(),
        },
        default_experiment: DefaultExperiment {
            start_time: M::INFO.start_time,
            stop_time: M::INFO.stop_time,
            step_size: M::INFO.step_size,
        },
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
    let mut body = String::new();
    let mut ser = quick_xml::se::Serializer::new(&mut body);
    ser.indent(' ', 2);
    md.serialize(ser)
        .expect("the model description serializes to XML");
    format!("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n{body}\n")
}
