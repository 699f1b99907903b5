//! The FMI 3.0 flavour of modelDescription.xml: `instantiationToken`, typed variable elements
//! (`Float64`, `Int32`, `Enumeration` of an `EnumerationType`) and a `ModelStructure` that names
//! variables by value reference.

use crate::{
    causality_name, type_definitions_of, units_of, variability_name, DefaultExperiment,
    Enumeration, LogCategories, UnitDefinitions,
};
use fmi_export::{Causality, CoSimModel, VarType, Variable};
use serde::Serialize;

#[derive(Serialize)]
#[serde(rename = "fmiModelDescription")]
struct ModelDescription {
    #[serde(rename = "@fmiVersion")]
    fmi_version: &'static str,
    #[serde(rename = "@modelName")]
    model_name: &'static str,
    #[serde(rename = "@instantiationToken")]
    instantiation_token: String,
    #[serde(rename = "@description")]
    description: &'static str,
    #[serde(rename = "@generationTool")]
    generation_tool: String,
    #[serde(rename = "@variableNamingConvention")]
    naming: &'static str,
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
    #[serde(rename = "@canBeInstantiatedOnlyOncePerProcess")]
    once_per_process: bool,
    #[serde(rename = "@canGetAndSetFMUState")]
    get_set_state: bool,
    #[serde(rename = "@canSerializeFMUState")]
    serialize_state: bool,
    #[serde(rename = "@providesDirectionalDerivatives")]
    directional_derivatives: bool,
    #[serde(rename = "@providesAdjointDerivatives")]
    adjoint_derivatives: bool,
    #[serde(rename = "@providesPerElementDependencies")]
    per_element_dependencies: bool,
    #[serde(rename = "@canHandleVariableCommunicationStepSize")]
    variable_step: bool,
    #[serde(rename = "@maxOutputDerivativeOrder")]
    max_output_derivative_order: u32,
    #[serde(rename = "@providesIntermediateUpdate")]
    intermediate_update: bool,
    #[serde(rename = "@mightReturnEarlyFromDoStep")]
    early_return: bool,
    #[serde(rename = "@canReturnEarlyAfterIntermediateUpdate")]
    early_return_after_update: bool,
    #[serde(rename = "@hasEventMode")]
    has_event_mode: bool,
    #[serde(rename = "@providesEvaluateDiscreteStates")]
    evaluate_discrete_states: bool,
}

#[derive(Serialize)]
struct TypeDefinitions {
    #[serde(rename = "EnumerationType")]
    types: Vec<EnumerationType>,
}

#[derive(Serialize)]
struct EnumerationType {
    #[serde(rename = "@name")]
    name: &'static str,
    #[serde(rename = "Item")]
    items: Vec<crate::Item>,
}

#[derive(Serialize)]
struct ModelVariables {
    #[serde(rename = "$value")]
    variables: Vec<ModelVariable>,
}

#[derive(Serialize)]
enum ModelVariable {
    Float64 {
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
        #[serde(rename = "@unit", skip_serializing_if = "Option::is_none")]
        unit: Option<&'static str>,
        #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
        min: Option<f64>,
        #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
        max: Option<f64>,
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<f64>,
    },
    Int32 {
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
        #[serde(rename = "@min", skip_serializing_if = "Option::is_none")]
        min: Option<i32>,
        #[serde(rename = "@max", skip_serializing_if = "Option::is_none")]
        max: Option<i32>,
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<i32>,
    },
    Enumeration {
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
        #[serde(rename = "@declaredType")]
        declared_type: &'static str,
        #[serde(rename = "@start", skip_serializing_if = "Option::is_none")]
        start: Option<i32>,
    },
}

#[derive(Serialize)]
struct ModelStructure {
    #[serde(rename = "$value")]
    unknowns: Vec<Unknown>,
}

#[derive(Serialize)]
enum Unknown {
    Output {
        #[serde(rename = "@valueReference")]
        value_reference: u32,
        #[serde(rename = "@dependencies")]
        dependencies: String,
        #[serde(rename = "@dependenciesKind", skip_serializing_if = "String::is_empty")]
        dependencies_kind: String,
    },
    InitialUnknown {
        #[serde(rename = "@valueReference")]
        value_reference: u32,
        #[serde(rename = "@dependencies")]
        dependencies: String,
        #[serde(rename = "@dependenciesKind", skip_serializing_if = "String::is_empty")]
        dependencies_kind: String,
    },
}

/// The FMI 3.0 modelDescription.xml of model `M` as a UTF-8 string.
///
/// The variables keep the names, value references, units and ranges of the FMI 2.0 description.
/// `ModelStructure/Output` lists every output with the value references of the knowns it
/// depends on directly at a communication point, inputs and parameters
/// ([`CoSimModel::output_dependencies`]); `InitialUnknown` lists every output with every input
/// and parameter ([`CoSimModel::initial_dependencies`]). Every kind is `dependent`: the law
/// is nonlinear in its knowns, and even `S1 = x1 - x1d` is not a constant factor times `x1`
/// for every `x1`, because the law saturates its inputs.
pub fn model_description<M: CoSimModel>() -> String {
    let vars = M::variables();
    let variables = vars
        .iter()
        .map(|v| {
            let start = M::start_value(v);
            let (name, value_reference, description) = (v.name, v.vr, v.description);
            let causality = causality_name(v.causality);
            let variability = variability_name(v.variability);
            match v.var_type {
                VarType::Real => ModelVariable::Float64 {
                    name,
                    value_reference,
                    description,
                    causality,
                    variability,
                    unit: v.unit,
                    min: v.min,
                    max: v.max,
                    start,
                },
                VarType::Integer => ModelVariable::Int32 {
                    name,
                    value_reference,
                    description,
                    causality,
                    variability,
                    min: v.min.map(|x| x as i32),
                    max: v.max.map(|x| x as i32),
                    start: start.map(|x| x as i32),
                },
                VarType::Enumeration(e) => ModelVariable::Enumeration {
                    name,
                    value_reference,
                    description,
                    causality,
                    variability,
                    declared_type: e.name,
                    start: start.map(|x| x as i32),
                },
            }
        })
        .collect();
    let outputs: Vec<_> = vars
        .iter()
        .filter(|v| v.causality == Causality::Output)
        .collect();
    let vrs =
        |deps: Vec<&Variable<M::Access>>| deps.iter().map(|d| d.vr.to_string()).collect::<Vec<_>>();
    let mut unknowns: Vec<Unknown> = outputs
        .iter()
        .map(|v| {
            let deps = vrs(M::output_dependencies(v, false));
            Unknown::Output {
                value_reference: v.vr,
                dependencies: deps.join(" "),
                dependencies_kind: vec!["dependent"; deps.len()].join(" "),
            }
        })
        .collect();
    let initial = vrs(M::initial_dependencies());
    unknowns.extend(outputs.iter().map(|v| Unknown::InitialUnknown {
        value_reference: v.vr,
        dependencies: initial.join(" "),
        dependencies_kind: vec!["dependent"; initial.len()].join(" "),
    }));
    let types: Vec<_> = type_definitions_of::<M>()
        .into_iter()
        .map(|(e, Enumeration { items })| EnumerationType {
            name: e.name,
            items,
        })
        .collect();
    let md = ModelDescription {
        fmi_version: "3.0",
        model_name: M::INFO.model_identifier,
        instantiation_token: M::guid().to_owned(),
        description: M::INFO.description,
        generation_tool: crate::generation_tool(),
        naming: "flat",
        co_simulation: CoSimulation {
            model_identifier: M::INFO.model_identifier,
            needs_execution_tool: false,
            once_per_process: false,
            get_set_state: true,
            serialize_state: true,
            directional_derivatives: false,
            adjoint_derivatives: false,
            per_element_dependencies: false,
            variable_step: true,
            max_output_derivative_order: 0,
            intermediate_update: false,
            early_return: false,
            early_return_after_update: false,
            has_event_mode: false,
            evaluate_discrete_states: false,
        },
        units: units_of::<M>(),
        types: (!types.is_empty()).then_some(TypeDefinitions { types }),
        log_categories: LogCategories::all(),
        default_experiment: DefaultExperiment::of::<M>(),
        variables: ModelVariables { variables },
        structure: ModelStructure { unknowns },
    };
    crate::to_xml(&md)
}
