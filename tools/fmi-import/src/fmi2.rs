//! The FMI 2.0 API: its function types, the loaded functions of a binary, and the model
//! description read with fmi-schema.

use super::model_description::*;
use anyhow::{anyhow, Context, Result};
use fmi_export::fmi2::types::*;
use fmi_schema::fmi2::{Causality, Fmi2ModelDescription, ScalarVariableElement};
use libloading::Library;
use std::str::FromStr;

pub(crate) type Instantiate = unsafe extern "C" fn(
    fmi2String,
    fmi2Type,
    fmi2String,
    fmi2String,
    *const fmi2CallbackFunctions,
    fmi2Boolean,
    fmi2Boolean,
) -> fmi2Component;
pub(crate) type Free = unsafe extern "C" fn(fmi2Component);
pub(crate) type Setup = unsafe extern "C" fn(
    fmi2Component,
    fmi2Boolean,
    fmi2Real,
    fmi2Real,
    fmi2Boolean,
    fmi2Real,
) -> fmi2Status;
pub(crate) type Plain = unsafe extern "C" fn(fmi2Component) -> fmi2Status;
pub(crate) type Get<T> =
    unsafe extern "C" fn(fmi2Component, *const u32, usize, *mut T) -> fmi2Status;
pub(crate) type Set<T> =
    unsafe extern "C" fn(fmi2Component, *const u32, usize, *const T) -> fmi2Status;
pub(crate) type DoStep =
    unsafe extern "C" fn(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2Status;

/// The FMI 2.0 functions the importer calls.
pub(crate) struct Api2 {
    pub(crate) instantiate: Instantiate,
    pub(crate) free_instance: Free,
    pub(crate) setup_experiment: Setup,
    pub(crate) enter_initialization_mode: Plain,
    pub(crate) exit_initialization_mode: Plain,
    pub(crate) terminate: Plain,
    pub(crate) get_real: Get<f64>,
    pub(crate) set_real: Set<f64>,
    pub(crate) get_integer: Get<i32>,
    pub(crate) set_integer: Set<i32>,
    pub(crate) get_boolean: Get<i32>,
    pub(crate) set_boolean: Set<i32>,
    pub(crate) do_step: DoStep,
}

macro_rules! sym {
    ($lib:expr, $name:literal) => {
        // SAFETY: the symbol has the FMI signature of its name.
        *unsafe { $lib.get(concat!($name, "\0").as_bytes()) }
            .with_context(|| format!("the FMU does not export {}", $name))?
    };
}

pub(crate) fn load_api2(lib: &Library) -> Result<Api2> {
    Ok(Api2 {
        instantiate: sym!(lib, "fmi2Instantiate"),
        free_instance: sym!(lib, "fmi2FreeInstance"),
        setup_experiment: sym!(lib, "fmi2SetupExperiment"),
        enter_initialization_mode: sym!(lib, "fmi2EnterInitializationMode"),
        exit_initialization_mode: sym!(lib, "fmi2ExitInitializationMode"),
        terminate: sym!(lib, "fmi2Terminate"),
        get_real: sym!(lib, "fmi2GetReal"),
        set_real: sym!(lib, "fmi2SetReal"),
        get_integer: sym!(lib, "fmi2GetInteger"),
        set_integer: sym!(lib, "fmi2SetInteger"),
        get_boolean: sym!(lib, "fmi2GetBoolean"),
        set_boolean: sym!(lib, "fmi2SetBoolean"),
        do_step: sym!(lib, "fmi2DoStep"),
    })
}

pub(crate) fn parse2(xml: &str) -> Result<Parsed> {
    let md = Fmi2ModelDescription::from_str(xml).map_err(|e| anyhow!("{e:?}"))?;
    let cs = md
        .co_simulation
        .as_ref()
        .ok_or_else(|| anyhow!("no CoSimulation element"))?;
    let variables = md
        .get_model_variables()
        .map(|v| {
            let base_type = match v.elem {
                ScalarVariableElement::Real(_) => BaseType::Real,
                ScalarVariableElement::Integer(_) => BaseType::Integer,
                ScalarVariableElement::Enumeration => BaseType::Enumeration,
                ScalarVariableElement::Boolean(_) => BaseType::Boolean,
                ScalarVariableElement::String => BaseType::String,
            };
            ImportedVariable {
                name: v.name.clone(),
                vr: v.value_reference,
                causality: match v.causality {
                    Causality::Parameter => "parameter",
                    Causality::CalculatedParameter => "calculatedParameter",
                    Causality::Input => "input",
                    Causality::Output => "output",
                    Causality::Local => "local",
                    Causality::Independent => "independent",
                }
                .to_string(),
                variability: v
                    .variability
                    .map(|x| format!("{x:?}").to_lowercase())
                    .unwrap_or_else(|| default_variability(base_type).to_string()),
                base_type,
            }
        })
        .collect();
    Ok((
        md.model_name.clone(),
        md.guid.clone(),
        cs.model_identifier.clone(),
        variables,
    ))
}
