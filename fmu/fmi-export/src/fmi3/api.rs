//! The FMI 3.0 Co-Simulation functions, generic over the model: each converts the C arguments
//! and hands over to the version-independent layer. [`crate::export_fmi3`] exports them, and the
//! functions of the interfaces the FMU does not provide, under their C names for one model.
#![allow(non_snake_case)]

use super::machine::{Fmi3, Func, Logger};
use super::types::*;
use crate::access::{self, Access};
use crate::fmu_states;
use crate::instance::{self, c_slice, c_slice_mut, c_str, guard, Instance, State, Status};
use crate::model::{Causality, CoSimModel, ModelError};
use std::ffi::{c_char, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

type R = Result<Status, ModelError>;
type I<M> = Instance<M, Fmi3>;

const FLOAT64: Access = Access::real("Float64");
const INT32: Access = Access::integer("Int32");
const INT64: Access = Access::enumeration("Int64");

fn err<T>(msg: impl Into<String>) -> Result<T, ModelError> {
    Err(ModelError(msg.into()))
}

fn run<M: CoSimModel>(
    c: fmi3Instance,
    func: Func,
    body: impl FnOnce(&mut I<M>) -> R,
) -> fmi3Status {
    guard::<M, Fmi3>(c as usize, func, body) as fmi3Status
}

/// The FMU's variables are all scalars: `nValues` must equal `nValueReferences`.
#[inline]
fn check_sizes(n_vr: usize, n_values: usize) -> Result<(), ModelError> {
    if n_vr != n_values {
        return err(format!(
            "nValues = {n_values} does not match the {n_vr} value references: every variable of this FMU is a scalar"
        ));
    }
    Ok(())
}

/// `fmi3InstantiateCoSimulation` for model `M`: NULL `resourcePath`, `logMessage` and
/// `intermediateUpdate` are fine; `eventModeUsed = true` and required intermediate variables
/// are refused (the FMU has no event mode and no intermediate variables).
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
#[allow(clippy::too_many_arguments)]
pub unsafe fn fmi3InstantiateCoSimulation<M: CoSimModel>(
    instance_name: fmi3String,
    instantiation_token: fmi3String,
    _resource_path: fmi3String,
    _visible: fmi3Boolean,
    logging_on: fmi3Boolean,
    event_mode_used: fmi3Boolean,
    _early_return_allowed: fmi3Boolean,
    _required_intermediate_variables: *const fmi3ValueReference,
    n_required_intermediate_variables: usize,
    instance_environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
    _intermediate_update: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    let result = catch_unwind(AssertUnwindSafe(|| {
        let logger = Logger {
            callback: log_message,
            environment: instance_environment,
        };
        let given = unsafe { c_str(instance_name, "instanceName") };
        let shown = match given {
            Ok(n) if !n.is_empty() => n,
            _ => "(unnamed)",
        };
        let problem = (|| {
            if given?.is_empty() {
                return err("instanceName is empty");
            }
            let token = unsafe { c_str(instantiation_token, "instantiationToken") }?;
            let expected = M::guid();
            if token != expected {
                return err(format!(
                    "instantiationToken {token} does not match this binary's {expected}"
                ));
            }
            if event_mode_used != 0 {
                return err(format!(
                    "eventModeUsed = true is not supported: {} has no event mode (hasEventMode=false) and never needs an event",
                    M::INFO.model_identifier
                ));
            }
            if n_required_intermediate_variables != 0 {
                return err(format!(
                    "{n_required_intermediate_variables} required intermediate variables given: {} has none",
                    M::INFO.model_identifier
                ));
            }
            Ok(())
        })();
        if let Err(e) = problem {
            instance::log_without_instance::<Fmi3>(
                &logger,
                shown,
                &format!("fmi3InstantiateCoSimulation: {e}"),
            );
            return std::ptr::null_mut();
        }
        let name = CString::new(shown).unwrap_or_default();
        let inst = Box::new(I::<M>::new(name, logger, logging_on != 0));
        match inst.register() {
            Some(handle) => handle as fmi3Instance,
            None => {
                instance::log_without_instance::<Fmi3>(
                    &logger,
                    shown,
                    "fmi3InstantiateCoSimulation: too many instances",
                );
                std::ptr::null_mut()
            }
        }
    }));
    result.unwrap_or(std::ptr::null_mut())
}

/// An instantiation function of an interface the FMU does not provide: logs why and returns
/// NULL.
pub fn instantiate_not_provided<M: CoSimModel>(
    function: &str,
    interface: &str,
    instance_environment: fmi3InstanceEnvironment,
    log_message: fmi3LogMessageCallback,
) -> fmi3Instance {
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let logger = Logger {
            callback: log_message,
            environment: instance_environment,
        };
        instance::log_without_instance::<Fmi3>(
            &logger,
            M::INFO.model_identifier,
            &format!(
                "{function}: {} is a Co-Simulation FMU; {interface} is not provided",
                M::INFO.model_identifier
            ),
        );
    }));
    std::ptr::null_mut()
}

/// A function of an interface or capability the FMU does not provide, for model `M`: fmi3Error
/// with a message.
pub fn not_provided<M: CoSimModel>(
    c: fmi3Instance,
    function: &'static str,
    why: &str,
) -> fmi3Status {
    run::<M>(c, Func::NotProvided(function), |_| err(why.to_owned()))
}

/// `fmi3FreeInstance` for model `M`.
pub fn fmi3FreeInstance<M: CoSimModel>(c: fmi3Instance) {
    let _ = catch_unwind(|| {
        if run::<M>(c, Func::FreeInstance, |_| Ok(Status::Ok)) == FMI3_OK {
            instance::free_instance::<M, Fmi3>(c as usize);
        }
    });
}

/// `fmi3SetDebugLogging` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
pub unsafe fn fmi3SetDebugLogging<M: CoSimModel>(
    c: fmi3Instance,
    logging_on: fmi3Boolean,
    n: usize,
    categories: *const fmi3String,
) -> fmi3Status {
    run::<M>(c, Func::SetDebugLogging, |inst| {
        let ptrs = unsafe { c_slice(categories, n, "categories") }?;
        let names = ptrs
            .iter()
            .map(|&p| unsafe { c_str(p, "category") })
            .collect::<Result<Vec<_>, _>>()?;
        inst.set_debug_logging(logging_on != 0, &names)?;
        Ok(Status::Ok)
    })
}

/// `fmi3EnterInitializationMode` for model `M`: the experiment's times come with it.
pub fn fmi3EnterInitializationMode<M: CoSimModel>(
    c: fmi3Instance,
    _tolerance_defined: fmi3Boolean,
    _tolerance: fmi3Float64,
    start_time: fmi3Float64,
    stop_time_defined: fmi3Boolean,
    stop_time: fmi3Float64,
) -> fmi3Status {
    run::<M>(c, Func::EnterInitializationMode, |inst| {
        let stop = (stop_time_defined != 0).then_some(stop_time);
        instance::check_experiment(start_time, stop)?;
        inst.current.start_time = start_time;
        inst.current.time = start_time;
        inst.current.stop_time = stop;
        inst.current.state = State::InitializationMode;
        Ok(Status::Ok)
    })
}

/// `fmi3ExitInitializationMode` for model `M`: checks every parameter; the instance goes to
/// Step Mode (event mode is not used).
pub fn fmi3ExitInitializationMode<M: CoSimModel>(c: fmi3Instance) -> fmi3Status {
    run::<M>(c, Func::ExitInitializationMode, |inst| {
        access::exit_initialization(inst)?;
        Ok(Status::Ok)
    })
}

/// `fmi3Terminate` for model `M`.
pub fn fmi3Terminate<M: CoSimModel>(c: fmi3Instance) -> fmi3Status {
    run::<M>(c, Func::Terminate, |inst| {
        inst.current.state = State::Terminated;
        Ok(Status::Ok)
    })
}

/// `fmi3Reset` for model `M`.
pub fn fmi3Reset<M: CoSimModel>(c: fmi3Instance) -> fmi3Status {
    run::<M>(c, Func::Reset, |inst| {
        inst.reset();
        Ok(Status::Ok)
    })
}

/// `fmi3GetFloat64` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
pub unsafe fn fmi3GetFloat64<M: CoSimModel>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: usize,
    values: *mut fmi3Float64,
    n_values: usize,
) -> fmi3Status {
    run::<M>(c, Func::Get("fmi3GetFloat64"), |inst| {
        check_sizes(n_vr, n_values)?;
        let vrs = unsafe { c_slice(vr, n_vr, "valueReferences") }?;
        let out = unsafe { c_slice_mut(values, n_values, "values") }?;
        access::get_reals(inst, vrs, out, FLOAT64)?;
        Ok(Status::Ok)
    })
}

/// `fmi3GetInt32` for model `M` (Integer variables).
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
pub unsafe fn fmi3GetInt32<M: CoSimModel>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: usize,
    values: *mut fmi3Int32,
    n_values: usize,
) -> fmi3Status {
    run::<M>(c, Func::Get("fmi3GetInt32"), |inst| {
        check_sizes(n_vr, n_values)?;
        let vrs = unsafe { c_slice(vr, n_vr, "valueReferences") }?;
        let out = unsafe { c_slice_mut(values, n_values, "values") }?;
        access::get_integers(inst, vrs, out, INT32)?;
        Ok(Status::Ok)
    })
}

/// `fmi3GetInt64` for model `M` (Enumeration variables, as FMI 3.0 accesses them).
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
pub unsafe fn fmi3GetInt64<M: CoSimModel>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: usize,
    values: *mut fmi3Int64,
    n_values: usize,
) -> fmi3Status {
    run::<M>(c, Func::Get("fmi3GetInt64"), |inst| {
        check_sizes(n_vr, n_values)?;
        let vrs = unsafe { c_slice(vr, n_vr, "valueReferences") }?;
        let out = unsafe { c_slice_mut(values, n_values, "values") }?;
        access::get_integers(inst, vrs, out, INT64)?;
        Ok(Status::Ok)
    })
}

/// A getter of a type the model has no variables of: fine for zero value references, an
/// unknown value reference otherwise.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
pub unsafe fn get_none<M: CoSimModel>(
    c: fmi3Instance,
    function: &'static str,
    type_name: &'static str,
    vr: *const fmi3ValueReference,
    n_vr: usize,
    n_values: Option<usize>,
) -> fmi3Status {
    run::<M>(c, Func::Get(function), |_| {
        none_of(type_name, vr, n_vr, n_values)
    })
}

/// A setter of a type the model has no variables of (see [`get_none`]).
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
pub unsafe fn set_none<M: CoSimModel>(
    c: fmi3Instance,
    function: &'static str,
    type_name: &'static str,
    vr: *const fmi3ValueReference,
    n_vr: usize,
    n_values: Option<usize>,
) -> fmi3Status {
    run::<M>(c, Func::Set(function), |_| {
        none_of(type_name, vr, n_vr, n_values)
    })
}

unsafe fn none_of(
    type_name: &str,
    vr: *const fmi3ValueReference,
    n_vr: usize,
    n_values: Option<usize>,
) -> R {
    if let Some(n) = n_values {
        check_sizes(n_vr, n)?;
    }
    let vrs = unsafe { c_slice(vr, n_vr, "valueReferences") }?;
    match vrs.first() {
        Some(vr) => err(format!(
            "unknown value reference {vr}: the model has no {type_name} variables"
        )),
        None => Ok(Status::Ok),
    }
}

/// `fmi3SetFloat64` for model `M`: all values or none.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
pub unsafe fn fmi3SetFloat64<M: CoSimModel>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: usize,
    values: *const fmi3Float64,
    n_values: usize,
) -> fmi3Status {
    run::<M>(c, Func::Set("fmi3SetFloat64"), |inst| {
        check_sizes(n_vr, n_values)?;
        let vrs = unsafe { c_slice(vr, n_vr, "valueReferences") }?;
        let values = unsafe { c_slice(values, n_values, "values") }?;
        access::set_reals(inst, vrs, values, FLOAT64)?;
        Ok(Status::Ok)
    })
}

/// `fmi3SetInt32` for model `M` (Integer variables): all values or none.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
pub unsafe fn fmi3SetInt32<M: CoSimModel>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: usize,
    values: *const fmi3Int32,
    n_values: usize,
) -> fmi3Status {
    run::<M>(c, Func::Set("fmi3SetInt32"), |inst| {
        check_sizes(n_vr, n_values)?;
        let vrs = unsafe { c_slice(vr, n_vr, "valueReferences") }?;
        let values = unsafe { c_slice(values, n_values, "values") }?;
        access::set_batch(
            inst,
            vrs,
            values,
            INT32,
            |var, v| access::check_integer(var, i64::from(v)).map(drop),
            M::set_integer,
        )?;
        Ok(Status::Ok)
    })
}

/// `fmi3SetInt64` for model `M` (Enumeration variables): all values or none.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
pub unsafe fn fmi3SetInt64<M: CoSimModel>(
    c: fmi3Instance,
    vr: *const fmi3ValueReference,
    n_vr: usize,
    values: *const fmi3Int64,
    n_values: usize,
) -> fmi3Status {
    run::<M>(c, Func::Set("fmi3SetInt64"), |inst| {
        check_sizes(n_vr, n_values)?;
        let vrs = unsafe { c_slice(vr, n_vr, "valueReferences") }?;
        let values = unsafe { c_slice(values, n_values, "values") }?;
        access::set_batch(
            inst,
            vrs,
            values,
            INT64,
            |var, v| access::check_integer(var, v).map(drop),
            // Checked above: an item of the enumeration, so it fits an i32.
            |m, var, v| m.set_integer(var, v as i32),
        )?;
        Ok(Status::Ok)
    })
}

/// The value references that output `vr` depends on in `state`: before
/// `fmi3ExitInitializationMode` the initial dependencies (every input and parameter, as
/// `InitialUnknown` declares), afterwards the knowns at a communication point (inputs and
/// parameters, as `ModelStructure/Output` declares). FMI 3.0.2, 2.2.10.
fn dependencies<M: CoSimModel>(
    vr: fmi3ValueReference,
    state: State,
) -> Result<Vec<u32>, ModelError> {
    let var = M::statics()
        .row(vr)
        .map(|i| &M::variables()[i])
        .ok_or_else(|| ModelError(format!("unknown value reference {vr}")))?;
    if var.causality != Causality::Output {
        return err(format!(
            "{} is not an output: dependencies are declared for outputs (ModelStructure/Output)",
            var.name
        ));
    }
    let deps = if matches!(state, State::Instantiated | State::InitializationMode) {
        M::initial_dependencies()
    } else {
        M::output_dependencies(var, false)
    };
    Ok(deps.iter().map(|d| d.vr).collect())
}

/// `fmi3GetNumberOfVariableDependencies` for model `M`, from the table.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
pub unsafe fn fmi3GetNumberOfVariableDependencies<M: CoSimModel>(
    c: fmi3Instance,
    vr: fmi3ValueReference,
    n: *mut usize,
) -> fmi3Status {
    run::<M>(c, Func::GetNumberOfVariableDependencies, |inst| {
        let count = dependencies::<M>(vr, inst.current.state)?.len();
        if n.is_null() {
            return err("nDependencies is NULL");
        }
        // SAFETY: non-null.
        unsafe { *n = count };
        Ok(Status::Ok)
    })
}

/// `fmi3GetVariableDependencies` for model `M`, from the table: every dependency is of kind
/// `fmi3Dependent` on a scalar (element index 0), as the XML declares.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
pub unsafe fn fmi3GetVariableDependencies<M: CoSimModel>(
    c: fmi3Instance,
    dependent: fmi3ValueReference,
    element_indices_of_dependent: *mut usize,
    independents: *mut fmi3ValueReference,
    element_indices_of_independents: *mut usize,
    dependency_kinds: *mut fmi3DependencyKind,
    n: usize,
) -> fmi3Status {
    run::<M>(c, Func::GetVariableDependencies, |inst| {
        let deps = dependencies::<M>(dependent, inst.current.state)?;
        let count = deps.len();
        if n != count {
            return err(format!(
                "nDependencies = {n}, but the variable has {count} dependencies"
            ));
        }
        let e1 =
            unsafe { c_slice_mut(element_indices_of_dependent, n, "elementIndicesOfDependent") }?;
        let ind = unsafe { c_slice_mut(independents, n, "independents") }?;
        let e2 = unsafe {
            c_slice_mut(
                element_indices_of_independents,
                n,
                "elementIndicesOfIndependents",
            )
        }?;
        let kinds = unsafe { c_slice_mut(dependency_kinds, n, "dependencyKinds") }?;
        for (i, &vr) in deps.iter().enumerate() {
            e1[i] = 0;
            ind[i] = vr;
            e2[i] = 0;
            kinds[i] = FMI3_DEPENDENT;
        }
        Ok(Status::Ok)
    })
}

/// `fmi3GetFMUState` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
pub unsafe fn fmi3GetFMUState<M: CoSimModel>(
    c: fmi3Instance,
    state: *mut fmi3FMUState,
) -> fmi3Status {
    run::<M>(c, Func::GetFMUState, |inst| unsafe {
        fmu_states::calls::get(inst, state)
    })
}

/// `fmi3SetFMUState` for model `M`.
pub fn fmi3SetFMUState<M: CoSimModel>(c: fmi3Instance, state: fmi3FMUState) -> fmi3Status {
    run::<M>(c, Func::SetFMUState, |inst| {
        fmu_states::calls::set(inst, state)
    })
}

/// `fmi3FreeFMUState` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
pub unsafe fn fmi3FreeFMUState<M: CoSimModel>(
    c: fmi3Instance,
    state: *mut fmi3FMUState,
) -> fmi3Status {
    run::<M>(c, Func::FreeFMUState, |inst| unsafe {
        fmu_states::calls::free(inst, state)
    })
}

/// `fmi3SerializedFMUStateSize` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
pub unsafe fn fmi3SerializedFMUStateSize<M: CoSimModel>(
    c: fmi3Instance,
    state: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    run::<M>(c, Func::SerializedFMUStateSize, |inst| unsafe {
        fmu_states::calls::size(inst, state, size)
    })
}

/// `fmi3SerializeFMUState` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
pub unsafe fn fmi3SerializeFMUState<M: CoSimModel>(
    c: fmi3Instance,
    state: fmi3FMUState,
    buffer: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    run::<M>(c, Func::SerializeFMUState, |inst| unsafe {
        fmu_states::calls::serialize_into(inst, state, buffer, size)
    })
}

/// `fmi3DeserializeFMUState` for model `M`: checks magic, version, checksum, FMI version and
/// instantiation token.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
pub unsafe fn fmi3DeserializeFMUState<M: CoSimModel>(
    c: fmi3Instance,
    buffer: *const fmi3Byte,
    size: usize,
    state: *mut fmi3FMUState,
) -> fmi3Status {
    run::<M>(c, Func::DeserializeFMUState, |inst| unsafe {
        fmu_states::calls::deserialize_into(inst, buffer, size, state)
    })
}

/// `fmi3DoStep` for model `M`: one synchronous step; reports no event, no termination, no
/// early return and `lastSuccessfulTime = t + h`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 3.0 standard requires.
#[allow(clippy::too_many_arguments)]
pub unsafe fn fmi3DoStep<M: CoSimModel>(
    c: fmi3Instance,
    current_communication_point: fmi3Float64,
    communication_step_size: fmi3Float64,
    _no_set_fmu_state_prior: fmi3Boolean,
    event_handling_needed: *mut fmi3Boolean,
    terminate_simulation: *mut fmi3Boolean,
    early_return: *mut fmi3Boolean,
    last_successful_time: *mut fmi3Float64,
) -> fmi3Status {
    run::<M>(c, Func::DoStep, |inst| {
        let (t, h) = (current_communication_point, communication_step_size);
        for (p, name) in [
            (event_handling_needed, "eventHandlingNeeded"),
            (terminate_simulation, "terminateSimulation"),
            (early_return, "earlyReturn"),
        ] {
            if p.is_null() {
                return err(format!("{name} is NULL"));
            }
        }
        if last_successful_time.is_null() {
            return err("lastSuccessfulTime is NULL");
        }
        instance::check_step(inst.current.time, inst.current.stop_time, t, h)?;
        inst.current.model.do_step(t, h)?;
        inst.current.time = t + h;
        let warning = inst.current.model.take_warning();
        // SAFETY: all four checked non-null above.
        unsafe {
            *event_handling_needed = 0;
            *terminate_simulation = 0;
            *early_return = 0;
            *last_successful_time = t + h;
        }
        Ok(instance::warn(inst, warning))
    })
}

/// `fmi3GetVersion`.
pub fn fmi3GetVersion() -> *const c_char {
    VERSION.as_ptr()
}
