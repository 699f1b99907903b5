//! The FMI 2.0 Co-Simulation functions, generic over the model: each converts the C arguments
//! and hands over to the version-independent layer. [`crate::export_fmi2`] exports them under
//! their C names for one model.
#![allow(non_snake_case)]

use super::machine::{Fmi2, Func, Logger};
use super::types::*;
use crate::access::{self, Access};
use crate::fmu_states;
use crate::instance::{self, c_slice, c_slice_mut, c_str, guard, Instance, State, Status};
use crate::model::{CoSimModel, ModelError};
use std::ffi::{c_char, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

type R = Result<Status, ModelError>;
type I<M> = Instance<M, Fmi2>;

const REAL: Access = Access::real("Real");
const INTEGER: Access = Access::integral("Integer");

fn err<T>(msg: impl Into<String>) -> Result<T, ModelError> {
    Err(ModelError(msg.into()))
}

fn run<M: CoSimModel>(
    c: fmi2Component,
    func: Func,
    body: impl FnOnce(&mut I<M>) -> R,
) -> fmi2Status {
    guard::<M, Fmi2>(c as usize, func, body) as fmi2Status
}

/// The answer to an access of a type the model has no variables of: fine for a zero count, an
/// unknown value reference otherwise.
fn no_variables_of(ty: &str, vrs: &[fmi2ValueReference]) -> R {
    match vrs.first() {
        Some(vr) => err(format!(
            "unknown value reference {vr}: the model has no {ty} variables"
        )),
        None => Ok(Status::Ok),
    }
}

/// `fmi2Instantiate` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2Instantiate<M: CoSimModel>(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    fmu_guid: fmi2String,
    _resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    let result = catch_unwind(AssertUnwindSafe(|| {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        // SAFETY: non-null, and the importer passes a valid struct.
        let functions = unsafe { *functions };
        let logger = Logger {
            callback: functions.logger,
            environment: functions.componentEnvironment,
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
            if fmu_type != FMI2_CO_SIMULATION {
                return err(format!(
                    "fmuType {fmu_type} is not supported: {} is a Co-Simulation FMU",
                    M::INFO.model_identifier
                ));
            }
            let guid = unsafe { c_str(fmu_guid, "fmuGUID") }?;
            let expected = M::guid();
            if guid != expected {
                return err(format!(
                    "fmuGUID {guid} does not match this binary's {expected}"
                ));
            }
            Ok(())
        })();
        if let Err(e) = problem {
            instance::log_without_instance::<Fmi2>(
                &logger,
                shown,
                &format!("fmi2Instantiate: {e}"),
            );
            return std::ptr::null_mut();
        }
        let name = CString::new(shown).unwrap_or_default();
        let inst = Box::new(I::<M>::new(name, logger, logging_on != 0));
        match inst.register() {
            Some(handle) => handle as fmi2Component,
            None => {
                instance::log_without_instance::<Fmi2>(
                    &logger,
                    shown,
                    "fmi2Instantiate: too many instances",
                );
                std::ptr::null_mut()
            }
        }
    }));
    result.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance` for model `M`.
pub fn fmi2FreeInstance<M: CoSimModel>(c: fmi2Component) {
    let _ = catch_unwind(|| {
        if run::<M>(c, Func::FreeInstance, |_| Ok(Status::Ok)) == FMI2_OK {
            instance::free_instance::<M, Fmi2>(c as usize);
        }
    });
}

/// `fmi2SetDebugLogging` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2SetDebugLogging<M: CoSimModel>(
    c: fmi2Component,
    logging_on: fmi2Boolean,
    n: usize,
    categories: *const fmi2String,
) -> fmi2Status {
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

/// `fmi2SetupExperiment` for model `M`.
pub fn fmi2SetupExperiment<M: CoSimModel>(
    c: fmi2Component,
    _tolerance_defined: fmi2Boolean,
    _tolerance: fmi2Real,
    start_time: fmi2Real,
    stop_time_defined: fmi2Boolean,
    stop_time: fmi2Real,
) -> fmi2Status {
    run::<M>(c, Func::SetupExperiment, |inst| {
        let stop = (stop_time_defined != 0).then_some(stop_time);
        instance::check_experiment(start_time, stop)?;
        inst.current.start_time = start_time;
        inst.current.time = start_time;
        inst.current.stop_time = stop;
        Ok(Status::Ok)
    })
}

/// `fmi2EnterInitializationMode` for model `M`.
pub fn fmi2EnterInitializationMode<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    run::<M>(c, Func::EnterInitializationMode, |inst| {
        inst.current.state = State::InitializationMode;
        Ok(Status::Ok)
    })
}

/// `fmi2ExitInitializationMode` for model `M`: checks every parameter.
pub fn fmi2ExitInitializationMode<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    run::<M>(c, Func::ExitInitializationMode, |inst| {
        access::exit_initialization(inst)?;
        Ok(Status::Ok)
    })
}

/// `fmi2Terminate` for model `M`.
pub fn fmi2Terminate<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    run::<M>(c, Func::Terminate, |inst| {
        inst.current.state = State::Terminated;
        Ok(Status::Ok)
    })
}

/// `fmi2Reset` for model `M`.
pub fn fmi2Reset<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    run::<M>(c, Func::Reset, |inst| {
        inst.reset();
        Ok(Status::Ok)
    })
}

/// `fmi2GetReal` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetReal<M: CoSimModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    run::<M>(c, Func::GetReal, |inst| {
        let vrs = unsafe { c_slice(vr, n, "vr") }?;
        let out = unsafe { c_slice_mut(value, n, "value") }?;
        access::get_reals(inst, vrs, out, REAL)?;
        Ok(Status::Ok)
    })
}

/// `fmi2GetInteger` for model `M` (Integer and Enumeration variables).
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetInteger<M: CoSimModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    run::<M>(c, Func::GetInteger, |inst| {
        let vrs = unsafe { c_slice(vr, n, "vr") }?;
        let out = unsafe { c_slice_mut(value, n, "value") }?;
        access::get_integers(inst, vrs, out, INTEGER)?;
        Ok(Status::Ok)
    })
}

/// `fmi2GetBoolean` for model `M`: the models have no Boolean variables.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetBoolean<M: CoSimModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    run::<M>(c, Func::GetBoolean, |_| {
        let vrs = unsafe { c_slice(vr, n, "vr") }?;
        unsafe { c_slice_mut(value, n, "value") }?;
        no_variables_of("Boolean", vrs)
    })
}

/// `fmi2GetString` for model `M`: the models have no String variables.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetString<M: CoSimModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    run::<M>(c, Func::GetString, |_| {
        let vrs = unsafe { c_slice(vr, n, "vr") }?;
        unsafe { c_slice_mut(value, n, "value") }?;
        no_variables_of("String", vrs)
    })
}

/// `fmi2SetReal` for model `M`: all values or none.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2SetReal<M: CoSimModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    run::<M>(c, Func::SetReal, |inst| {
        let vrs = unsafe { c_slice(vr, n, "vr") }?;
        let values = unsafe { c_slice(value, n, "value") }?;
        access::set_reals(inst, vrs, values, REAL)?;
        Ok(Status::Ok)
    })
}

/// `fmi2SetInteger` for model `M` (Integer and Enumeration variables): all values or none.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2SetInteger<M: CoSimModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    run::<M>(c, Func::SetInteger, |inst| {
        let vrs = unsafe { c_slice(vr, n, "vr") }?;
        let values = unsafe { c_slice(value, n, "value") }?;
        access::set_batch(
            inst,
            vrs,
            values,
            INTEGER,
            |var, v| access::check_integer(var, i64::from(v)).map(drop),
            M::set_integer,
        )?;
        Ok(Status::Ok)
    })
}

/// `fmi2SetBoolean` for model `M`: the models have no Boolean variables.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2SetBoolean<M: CoSimModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    run::<M>(c, Func::SetBoolean, |_| {
        let vrs = unsafe { c_slice(vr, n, "vr") }?;
        unsafe { c_slice(value, n, "value") }?;
        no_variables_of("Boolean", vrs)
    })
}

/// `fmi2SetString` for model `M`: the models have no String variables.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2SetString<M: CoSimModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2String,
) -> fmi2Status {
    run::<M>(c, Func::SetString, |_| {
        let vrs = unsafe { c_slice(vr, n, "vr") }?;
        unsafe { c_slice(value, n, "value") }?;
        no_variables_of("String", vrs)
    })
}

/// `fmi2GetFMUstate` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetFMUstate<M: CoSimModel>(
    c: fmi2Component,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    run::<M>(c, Func::GetFMUstate, |inst| unsafe {
        fmu_states::calls::get(inst, state)
    })
}

/// `fmi2SetFMUstate` for model `M`.
pub fn fmi2SetFMUstate<M: CoSimModel>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    run::<M>(c, Func::SetFMUstate, |inst| {
        fmu_states::calls::set(inst, state)
    })
}

/// `fmi2FreeFMUstate` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2FreeFMUstate<M: CoSimModel>(
    c: fmi2Component,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    run::<M>(c, Func::FreeFMUstate, |inst| unsafe {
        fmu_states::calls::free(inst, state)
    })
}

/// `fmi2SerializedFMUstateSize` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2SerializedFMUstateSize<M: CoSimModel>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    run::<M>(c, Func::SerializedFMUstateSize, |inst| unsafe {
        fmu_states::calls::size(inst, state, size)
    })
}

/// `fmi2SerializeFMUstate` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2SerializeFMUstate<M: CoSimModel>(
    c: fmi2Component,
    state: fmi2FMUstate,
    buffer: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    run::<M>(c, Func::SerializeFMUstate, |inst| unsafe {
        fmu_states::calls::serialize_into(inst, state, buffer.cast(), size)
    })
}

/// `fmi2DeSerializeFMUstate` for model `M`: checks magic, version, checksum, FMI version and
/// GUID.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2DeSerializeFMUstate<M: CoSimModel>(
    c: fmi2Component,
    buffer: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    run::<M>(c, Func::DeSerializeFMUstate, |inst| unsafe {
        fmu_states::calls::deserialize_into(inst, buffer.cast(), size, state)
    })
}

/// `fmi2GetDirectionalDerivative` for model `M`: not provided.
pub fn fmi2GetDirectionalDerivative<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    run::<M>(c, Func::GetDirectionalDerivative, |_| {
        err("directional derivatives are not provided (providesDirectionalDerivative=false)")
    })
}

/// `fmi2SetRealInputDerivatives` for model `M`: not supported.
pub fn fmi2SetRealInputDerivatives<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    run::<M>(c, Func::SetRealInputDerivatives, |_| {
        err("input derivatives are not supported (canInterpolateInputs=false): inputs are held over a step")
    })
}

/// `fmi2GetRealOutputDerivatives` for model `M`: not provided.
pub fn fmi2GetRealOutputDerivatives<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    run::<M>(c, Func::GetRealOutputDerivatives, |_| {
        err("output derivatives are not provided (maxOutputDerivativeOrder=0)")
    })
}

/// A Model Exchange function for model `M`: the FMU is Co-Simulation only.
pub fn model_exchange<M: CoSimModel>(c: fmi2Component, name: &str) -> fmi2Status {
    run::<M>(c, Func::ModelExchange, |_| {
        err(format!(
            "{name}: {} is a Co-Simulation FMU; Model Exchange is not provided",
            M::INFO.model_identifier
        ))
    })
}

/// `fmi2DoStep` for model `M`.
pub fn fmi2DoStep<M: CoSimModel>(
    c: fmi2Component,
    current_communication_point: fmi2Real,
    step_size: fmi2Real,
    _no_set_fmu_state_prior: fmi2Boolean,
) -> fmi2Status {
    run::<M>(c, Func::DoStep, |inst| {
        let (t, h) = (current_communication_point, step_size);
        instance::check_step(inst.current.time, inst.current.stop_time, t, h)?;
        inst.current.model.do_step(t, h)?;
        inst.current.time = t + h;
        let warning = inst.current.model.take_warning();
        Ok(instance::warn(inst, warning))
    })
}

/// `fmi2CancelStep` for model `M`: steps are synchronous.
pub fn fmi2CancelStep<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    run::<M>(c, Func::CancelStep, |_| {
        err("no asynchronous step to cancel")
    })
}

/// `fmi2GetStatus` for model `M`: steps are synchronous.
pub fn fmi2GetStatus<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    run::<M>(c, Func::GetStatus, |_| {
        err("fmi2GetStatus: steps are synchronous, there is no step status to report")
    })
}

/// `fmi2GetRealStatus` for model `M`: fmi2LastSuccessfulTime.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetRealStatus<M: CoSimModel>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    run::<M>(c, Func::GetRealStatus, |inst| {
        if kind != FMI2_LAST_SUCCESSFUL_TIME {
            return err(format!("status kind {kind} is not available as a Real"));
        }
        if value.is_null() {
            return err("value is NULL");
        }
        // SAFETY: non-null.
        unsafe { *value = inst.current.time };
        Ok(Status::Ok)
    })
}

/// `fmi2GetIntegerStatus` for model `M`: nothing to report.
pub fn fmi2GetIntegerStatus<M: CoSimModel>(c: fmi2Component, kind: fmi2StatusKind) -> fmi2Status {
    run::<M>(c, Func::GetIntegerStatus, |_| {
        err(format!("status kind {kind} is not available as an Integer"))
    })
}

/// `fmi2GetBooleanStatus` for model `M`: fmi2Terminated, always false.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetBooleanStatus<M: CoSimModel>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    run::<M>(c, Func::GetBooleanStatus, |_| {
        if kind != FMI2_TERMINATED {
            return err(format!("status kind {kind} is not available as a Boolean"));
        }
        if value.is_null() {
            return err("value is NULL");
        }
        // SAFETY: non-null. The model never asks to terminate early.
        unsafe { *value = 0 };
        Ok(Status::Ok)
    })
}

/// `fmi2GetStringStatus` for model `M`: nothing to report.
pub fn fmi2GetStringStatus<M: CoSimModel>(c: fmi2Component, kind: fmi2StatusKind) -> fmi2Status {
    run::<M>(c, Func::GetStringStatus, |_| {
        err(format!("status kind {kind} is not available as a String"))
    })
}

/// `fmi2GetTypesPlatform`.
pub fn fmi2GetTypesPlatform() -> *const c_char {
    TYPES_PLATFORM.as_ptr()
}

/// `fmi2GetVersion`.
pub fn fmi2GetVersion() -> *const c_char {
    VERSION.as_ptr()
}
