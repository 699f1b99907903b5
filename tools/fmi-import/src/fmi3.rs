//! The FMI 3.0 API: its function types, the loaded functions of a binary, and the model
//! description read with serde ([`super::model_description::fmi3_description`]).

use super::fmi2::{Free, Plain};
use super::model_description::*;
use anyhow::{anyhow, Context, Result};
use fmi_export::fmi3::types as t3;
use libloading::Library;

pub(crate) type Instantiate3 = unsafe extern "C" fn(
    t3::fmi3String,
    t3::fmi3String,
    t3::fmi3String,
    t3::fmi3Boolean,
    t3::fmi3Boolean,
    t3::fmi3Boolean,
    t3::fmi3Boolean,
    *const u32,
    usize,
    t3::fmi3InstanceEnvironment,
    t3::fmi3LogMessageCallback,
    t3::fmi3IntermediateUpdateCallback,
) -> t3::fmi3Instance;
pub(crate) type EnterInit3 = unsafe extern "C" fn(
    t3::fmi3Instance,
    t3::fmi3Boolean,
    f64,
    f64,
    t3::fmi3Boolean,
    f64,
) -> t3::fmi3Status;
pub(crate) type Get3<T> =
    unsafe extern "C" fn(t3::fmi3Instance, *const u32, usize, *mut T, usize) -> t3::fmi3Status;
pub(crate) type Set3<T> =
    unsafe extern "C" fn(t3::fmi3Instance, *const u32, usize, *const T, usize) -> t3::fmi3Status;
pub(crate) type DoStep3 = unsafe extern "C" fn(
    t3::fmi3Instance,
    f64,
    f64,
    t3::fmi3Boolean,
    *mut t3::fmi3Boolean,
    *mut t3::fmi3Boolean,
    *mut t3::fmi3Boolean,
    *mut f64,
) -> t3::fmi3Status;

/// The FMI 3.0 functions the importer calls.
pub(crate) struct Api3 {
    pub(crate) instantiate: Instantiate3,
    pub(crate) free_instance: Free,
    pub(crate) enter_initialization_mode: EnterInit3,
    pub(crate) exit_initialization_mode: Plain,
    pub(crate) terminate: Plain,
    pub(crate) get_float64: Get3<f64>,
    pub(crate) set_float64: Set3<f64>,
    pub(crate) get_int32: Get3<i32>,
    pub(crate) set_int32: Set3<i32>,
    pub(crate) get_int64: Get3<i64>,
    pub(crate) set_int64: Set3<i64>,
    pub(crate) get_boolean: Get3<u8>,
    pub(crate) set_boolean: Set3<u8>,
    pub(crate) do_step: DoStep3,
}

macro_rules! sym {
    ($lib:expr, $name:literal) => {
        // SAFETY: the symbol has the FMI signature of its name.
        *unsafe { $lib.get(concat!($name, "\0").as_bytes()) }
            .with_context(|| format!("the FMU does not export {}", $name))?
    };
}

pub(crate) fn load_api3(lib: &Library) -> Result<Api3> {
    Ok(Api3 {
        instantiate: sym!(lib, "fmi3InstantiateCoSimulation"),
        free_instance: sym!(lib, "fmi3FreeInstance"),
        enter_initialization_mode: sym!(lib, "fmi3EnterInitializationMode"),
        exit_initialization_mode: sym!(lib, "fmi3ExitInitializationMode"),
        terminate: sym!(lib, "fmi3Terminate"),
        get_float64: sym!(lib, "fmi3GetFloat64"),
        set_float64: sym!(lib, "fmi3SetFloat64"),
        get_int32: sym!(lib, "fmi3GetInt32"),
        set_int32: sym!(lib, "fmi3SetInt32"),
        get_int64: sym!(lib, "fmi3GetInt64"),
        set_int64: sym!(lib, "fmi3SetInt64"),
        get_boolean: sym!(lib, "fmi3GetBoolean"),
        set_boolean: sym!(lib, "fmi3SetBoolean"),
        do_step: sym!(lib, "fmi3DoStep"),
    })
}

pub(crate) fn parse3(xml: &str) -> Result<Parsed> {
    use fmi3_description::Variable as V;
    let md: fmi3_description::ModelDescription =
        quick_xml::de::from_str(xml).map_err(|e| anyhow!("{e}"))?;
    let cs = md
        .co_simulation
        .ok_or_else(|| anyhow!("no CoSimulation element"))?;
    let variables = md
        .model_variables
        .variables
        .into_iter()
        .map(|v| {
            let (base_type, a) = match v {
                V::Float64(a) => (BaseType::Real, a),
                V::Int32(a) => (BaseType::Integer, a),
                V::Int64(a) => (BaseType::Int64, a),
                V::Enumeration(a) => (BaseType::Enumeration, a),
                V::Boolean(a) => (BaseType::Boolean, a),
                V::String(a) => (BaseType::String, a),
                V::Float32(a)
                | V::Int8(a)
                | V::UInt8(a)
                | V::Int16(a)
                | V::UInt16(a)
                | V::UInt32(a)
                | V::UInt64(a)
                | V::Binary(a)
                | V::Clock(a) => (BaseType::Other, a),
            };
            ImportedVariable {
                name: a.name,
                vr: a.value_reference,
                causality: a.causality.unwrap_or_else(|| "local".into()),
                variability: a
                    .variability
                    .unwrap_or_else(|| default_variability(base_type).into()),
                base_type,
            }
        })
        .collect();
    Ok((
        md.model_name,
        md.instantiation_token,
        cs.model_identifier,
        variables,
    ))
}
