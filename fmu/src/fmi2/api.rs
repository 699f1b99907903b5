//! The FMI 2.0 Co-Simulation functions, generic over the model. [`crate::export_fmi2`] exports
//! them under their C names for one model.
#![allow(non_snake_case)]

use super::instance::{c_slice, c_slice_mut, c_str, guard, Instance, Snapshot};
use super::machine::{Func, State};
use super::types::*;
use crate::cosim::{Causality, CoSimModel, ModelError, VarType, Variability};
use std::ffi::{c_char, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

type R = Result<fmi2Status, ModelError>;

fn err<T>(msg: impl Into<String>) -> Result<T, ModelError> {
    Err(ModelError(msg.into()))
}

/// The answer to an access of a type the model has no variables of: fine for a zero count, an
/// unknown value reference otherwise.
fn no_variables_of(ty: &str, vrs: &[fmi2ValueReference]) -> R {
    match vrs.first() {
        Some(vr) => err(format!(
            "unknown value reference {vr}: the model has no {ty} variables"
        )),
        None => Ok(FMI2_OK),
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
        let name = match unsafe { c_str(instance_name, "instanceName") } {
            Ok(n) if !n.is_empty() => CString::new(n).unwrap_or_default(),
            _ => c"(unnamed)".to_owned(),
        };
        let instance = Instance::<M>::new(
            name,
            functions.logger,
            functions.componentEnvironment,
            logging_on != 0,
        );
        let problem = (|| {
            let given = unsafe { c_str(instance_name, "instanceName") }?;
            if given.is_empty() {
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
        match problem {
            Ok(()) => Box::new(instance).into_component(),
            Err(e) => {
                instance.log_error(&format!("fmi2Instantiate: {e}"));
                std::ptr::null_mut()
            }
        }
    }));
    result.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2FreeInstance<M: CoSimModel>(c: fmi2Component) {
    let _ = catch_unwind(|| unsafe {
        // The guard validates `c` and the call sequence before the instance is dropped.
        let ok = guard::<M>(c, Func::FreeInstance, |_| Ok(FMI2_OK));
        if ok == FMI2_OK {
            Instance::<M>::free(c);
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
    guard::<M>(c, Func::SetDebugLogging, |inst| {
        let ptrs = unsafe { c_slice(categories, n, "categories") }?;
        let names = ptrs
            .iter()
            .map(|&p| unsafe { c_str(p, "category") })
            .collect::<Result<Vec<_>, _>>()?;
        inst.set_debug_logging(logging_on != 0, &names)?;
        Ok(FMI2_OK)
    })
}

/// `fmi2SetupExperiment` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2SetupExperiment<M: CoSimModel>(
    c: fmi2Component,
    _tolerance_defined: fmi2Boolean,
    _tolerance: fmi2Real,
    start_time: fmi2Real,
    stop_time_defined: fmi2Boolean,
    stop_time: fmi2Real,
) -> fmi2Status {
    guard::<M>(c, Func::SetupExperiment, |inst| {
        if !start_time.is_finite() {
            return err(format!("startTime {start_time} is not finite"));
        }
        let stop = if stop_time_defined != 0 {
            if !(stop_time.is_finite() && stop_time >= start_time) {
                return err(format!(
                    "stopTime {stop_time} must be finite and >= startTime {start_time}"
                ));
            }
            Some(stop_time)
        } else {
            None
        };
        inst.current.start_time = start_time;
        inst.current.time = start_time;
        inst.current.stop_time = stop;
        Ok(FMI2_OK)
    })
}

/// `fmi2EnterInitializationMode` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2EnterInitializationMode<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    guard::<M>(c, Func::EnterInitializationMode, |inst| {
        inst.current.state = State::InitializationMode;
        Ok(FMI2_OK)
    })
}

/// `fmi2ExitInitializationMode` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2ExitInitializationMode<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    guard::<M>(c, Func::ExitInitializationMode, |inst| {
        let mut model = inst.current.model.clone();
        model.exit_initialization()?;
        inst.current.model = model;
        inst.current.time = inst.current.start_time;
        inst.current.state = State::StepComplete;
        Ok(FMI2_OK)
    })
}

/// `fmi2Terminate` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2Terminate<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    guard::<M>(c, Func::Terminate, |inst| {
        inst.current.state = State::Terminated;
        Ok(FMI2_OK)
    })
}

/// `fmi2Reset` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2Reset<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    guard::<M>(c, Func::Reset, |inst| {
        inst.reset();
        Ok(FMI2_OK)
    })
}

/// The variable of value reference `vr` and type `ty`.
fn lookup<M: CoSimModel>(
    vr: fmi2ValueReference,
    ty: VarType,
) -> Result<&'static crate::cosim::Variable<M::Access>, ModelError> {
    M::variable(vr, ty)
        .ok_or_else(|| ModelError(format!("unknown value reference {vr} for type {ty:?}")))
}

/// Whether `var` may be set in `state` (FMI 2.0, section 4.2.4: before the end of initialization
/// parameters and inputs; afterwards inputs and tunable parameters only).
fn check_settable<A>(var: &crate::cosim::Variable<A>, state: State) -> Result<(), ModelError> {
    match (var.causality, var.variability, state) {
        (Causality::Output, _, _) => err(format!("{} is an output and cannot be set", var.name)),
        (Causality::Parameter, Variability::Fixed, State::StepComplete) => err(format!(
            "{} is a fixed parameter and cannot be set after initialization",
            var.name
        )),
        _ => Ok(()),
    }
}

/// Applies a batch of writes to a copy of the model and commits it only if every write and the
/// validation after it succeed, so a rejected call changes nothing. Allocates nothing.
fn set_batch<M: CoSimModel, T: Copy>(
    inst: &mut Instance<M>,
    vrs: &[fmi2ValueReference],
    values: &[T],
    ty: VarType,
    mut write: impl FnMut(&mut M, &crate::cosim::Variable<M::Access>, T) -> Result<(), ModelError>,
) -> R {
    let state = inst.current.state;
    let mut model = inst.current.model.clone();
    let mut parameter_changed = false;
    for (&vr, &value) in vrs.iter().zip(values) {
        let var = lookup::<M>(vr, ty)?;
        check_settable(var, state)?;
        write(&mut model, var, value)?;
        parameter_changed |= var.causality == Causality::Parameter;
    }
    if state == State::StepComplete && parameter_changed {
        model.validate_tunable()?;
    }
    inst.current.model = model;
    Ok(FMI2_OK)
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
    guard::<M>(c, Func::GetReal, |inst| {
        let vrs = unsafe { c_slice(vr, n, "vr") }?;
        let out = unsafe { c_slice_mut(value, n, "value") }?;
        for (&vr, slot) in vrs.iter().zip(out) {
            *slot = inst
                .current
                .model
                .get_real(lookup::<M>(vr, VarType::Real)?)?;
        }
        Ok(FMI2_OK)
    })
}

/// `fmi2GetInteger` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetInteger<M: CoSimModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    guard::<M>(c, Func::GetInteger, |inst| {
        let vrs = unsafe { c_slice(vr, n, "vr") }?;
        let out = unsafe { c_slice_mut(value, n, "value") }?;
        for (&vr, slot) in vrs.iter().zip(out) {
            *slot = inst
                .current
                .model
                .get_integer(lookup::<M>(vr, VarType::Integer)?)?;
        }
        Ok(FMI2_OK)
    })
}

/// `fmi2GetBoolean` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetBoolean<M: CoSimModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    guard::<M>(c, Func::GetBoolean, |_| {
        let vrs = unsafe { c_slice(vr, n, "vr") }?;
        unsafe { c_slice_mut(value, n, "value") }?;
        no_variables_of("Boolean", vrs)
    })
}

/// `fmi2GetString` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetString<M: CoSimModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    guard::<M>(c, Func::GetString, |_| {
        let vrs = unsafe { c_slice(vr, n, "vr") }?;
        unsafe { c_slice_mut(value, n, "value") }?;
        no_variables_of("String", vrs)
    })
}

/// `fmi2SetReal` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2SetReal<M: CoSimModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    guard::<M>(c, Func::SetReal, |inst| {
        let vrs = unsafe { c_slice(vr, n, "vr") }?;
        let values = unsafe { c_slice(value, n, "value") }?;
        set_batch(inst, vrs, values, VarType::Real, |m, var, v: f64| {
            if !v.is_finite() {
                return err(format!(
                    "{} = {v} rejected: the value must be finite",
                    var.name
                ));
            }
            m.set_real(var, v)
        })
    })
}

/// `fmi2SetInteger` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2SetInteger<M: CoSimModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    guard::<M>(c, Func::SetInteger, |inst| {
        let vrs = unsafe { c_slice(vr, n, "vr") }?;
        let values = unsafe { c_slice(value, n, "value") }?;
        set_batch(inst, vrs, values, VarType::Integer, |m, var, v: i32| {
            m.set_integer(var, v)
        })
    })
}

/// `fmi2SetBoolean` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2SetBoolean<M: CoSimModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    guard::<M>(c, Func::SetBoolean, |_| {
        let vrs = unsafe { c_slice(vr, n, "vr") }?;
        unsafe { c_slice(value, n, "value") }?;
        no_variables_of("Boolean", vrs)
    })
}

/// `fmi2SetString` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2SetString<M: CoSimModel>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2String,
) -> fmi2Status {
    guard::<M>(c, Func::SetString, |_| {
        let vrs = unsafe { c_slice(vr, n, "vr") }?;
        unsafe { c_slice(value, n, "value") }?;
        no_variables_of("String", vrs)
    })
}

/// The snapshot behind an FMU state pointer this instance handed out.
fn owned_snapshot<M: CoSimModel>(
    inst: &Instance<M>,
    state: fmi2FMUstate,
) -> Result<*mut Snapshot<M>, ModelError> {
    if state.is_null() {
        return err("FMUstate is NULL");
    }
    if !inst.saved_states.contains(&(state as usize)) {
        return err("FMUstate was not created by this instance or was already freed");
    }
    Ok(state.cast())
}

/// Stores `snapshot` in `*state`: a new state if `*state` is NULL, else overwrites the one there.
unsafe fn store_snapshot<M: CoSimModel>(
    inst: &mut Instance<M>,
    state: *mut fmi2FMUstate,
    snapshot: Snapshot<M>,
) -> R {
    if state.is_null() {
        return err("the FMUstate pointer is NULL");
    }
    // SAFETY: non-null pointer to the importer's fmi2FMUstate variable.
    let existing = unsafe { *state };
    if existing.is_null() {
        let ptr = Box::into_raw(Box::new(snapshot));
        inst.saved_states.insert(ptr as usize);
        // SAFETY: as above.
        unsafe { *state = ptr.cast() };
    } else {
        let ptr = owned_snapshot(inst, existing)?;
        // SAFETY: a live snapshot owned by this instance.
        unsafe { *ptr = snapshot };
    }
    Ok(FMI2_OK)
}

/// `fmi2GetFMUstate` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetFMUstate<M: CoSimModel>(
    c: fmi2Component,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    guard::<M>(c, Func::GetFMUstate, |inst| {
        let snapshot = inst.current.clone();
        unsafe { store_snapshot(inst, state, snapshot) }
    })
}

/// `fmi2SetFMUstate` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2SetFMUstate<M: CoSimModel>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    guard::<M>(c, Func::SetFMUstate, |inst| {
        let ptr = owned_snapshot(inst, state)?;
        // SAFETY: a live snapshot owned by this instance.
        inst.current = unsafe { (*ptr).clone() };
        Ok(FMI2_OK)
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
    guard::<M>(c, Func::FreeFMUstate, |inst| {
        if state.is_null() {
            return err("the FMUstate pointer is NULL");
        }
        // SAFETY: non-null pointer to the importer's variable.
        let existing = unsafe { *state };
        if existing.is_null() {
            return Ok(FMI2_OK);
        }
        let ptr = owned_snapshot(inst, existing)?;
        inst.saved_states.remove(&(ptr as usize));
        // SAFETY: owned by this instance and now unregistered, so dropped exactly once.
        drop(unsafe { Box::from_raw(ptr) });
        unsafe { *state = std::ptr::null_mut() };
        Ok(FMI2_OK)
    })
}

/// The magic bytes that open a serialized state.
const MAGIC: &[u8; 8] = b"PRNNFMI2";
/// The version of the envelope around the model's bytes.
const ENVELOPE_VERSION: u32 = 1;

/// The serialized form of a snapshot: magic, envelope version, GUID, state machine, time, the
/// model's bytes and a CRC-32 of all that precedes it.
pub fn serialize_snapshot<M: CoSimModel>(s: &Snapshot<M>) -> Vec<u8> {
    let mut out = Vec::with_capacity(512);
    out.extend_from_slice(MAGIC);
    let guid = M::guid();
    {
        let mut w = crate::codec::Writer(&mut out);
        w.u32(ENVELOPE_VERSION);
        w.u32(guid.len() as u32);
    }
    out.extend_from_slice(guid.as_bytes());
    let mut payload = Vec::with_capacity(384);
    s.model.serialize(&mut payload);
    let mut w = crate::codec::Writer(&mut out);
    w.u32(s.state.code());
    w.f64(s.start_time);
    w.bool(s.stop_time.is_some());
    w.f64(s.stop_time.unwrap_or(0.0));
    w.f64(s.time);
    w.u32(payload.len() as u32);
    out.extend_from_slice(&payload);
    let crc = crc32fast::hash(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    out
}

/// Parses bytes written by [`serialize_snapshot`], checking every part.
pub fn deserialize_snapshot<M: CoSimModel>(bytes: &[u8]) -> Result<Snapshot<M>, ModelError> {
    if bytes.len() < MAGIC.len() + 4 || &bytes[..MAGIC.len()] != MAGIC {
        return err("not a serialized state of this FMU (bad magic bytes or too short)");
    }
    let (body, crc) = bytes.split_at(bytes.len() - 4);
    let crc = u32::from_le_bytes(crc.try_into().expect("4 bytes"));
    let mut r = crate::codec::Reader::new(&body[MAGIC.len()..]);
    let version = r.u32()?;
    if version != ENVELOPE_VERSION {
        return err(format!(
            "serialized state has format version {version}, this FMU reads version {ENVELOPE_VERSION}"
        ));
    }
    if crc32fast::hash(body) != crc {
        return err("serialized state is corrupt (checksum mismatch)");
    }
    let guid_len = r.u32()? as usize;
    let rest = r.rest();
    if guid_len > rest.len() || rest[..guid_len] != *M::guid().as_bytes() {
        return err(
            "serialized state comes from another FMU or another version of it (GUID differs)",
        );
    }
    let mut r = crate::codec::Reader::new(&rest[guid_len..]);
    let state = State::from_code(r.u32()?)
        .filter(|s| !matches!(s, State::StepInProgress | State::Fatal))
        .ok_or_else(|| ModelError("serialized state is corrupt: unknown FMI state".into()))?;
    let start_time = r.f64()?;
    let stop_defined = r.bool()?;
    let stop = r.f64()?;
    let time = r.f64()?;
    if !(start_time.is_finite() && stop.is_finite() && time.is_finite()) {
        return err("serialized state is corrupt: non-finite time");
    }
    let len = r.u32()? as usize;
    let payload = r.rest();
    if payload.len() != len {
        return err("serialized state is truncated or has trailing bytes");
    }
    let model = M::deserialize(payload)?;
    Ok(Snapshot {
        model,
        state,
        start_time,
        stop_time: stop_defined.then_some(stop),
        time,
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
    guard::<M>(c, Func::SerializedFMUstateSize, |inst| {
        let ptr = owned_snapshot(inst, state)?;
        if size.is_null() {
            return err("size is NULL");
        }
        // SAFETY: live snapshot; `size` non-null.
        unsafe { *size = serialize_snapshot(&*ptr).len() };
        Ok(FMI2_OK)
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
    guard::<M>(c, Func::SerializeFMUstate, |inst| {
        let ptr = owned_snapshot(inst, state)?;
        // SAFETY: live snapshot.
        let bytes = serialize_snapshot(unsafe { &*ptr });
        if size < bytes.len() {
            return err(format!(
                "buffer of {size} bytes is too small: the state needs {}",
                bytes.len()
            ));
        }
        let out = unsafe { c_slice_mut(buffer.cast::<u8>(), bytes.len(), "serializedState") }?;
        out.copy_from_slice(&bytes);
        Ok(FMI2_OK)
    })
}

/// `fmi2DeSerializeFMUstate` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2DeSerializeFMUstate<M: CoSimModel>(
    c: fmi2Component,
    buffer: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    guard::<M>(c, Func::DeSerializeFMUstate, |inst| {
        let bytes = unsafe { c_slice(buffer.cast::<u8>(), size, "serializedState") }?;
        let snapshot = deserialize_snapshot::<M>(bytes)?;
        unsafe { store_snapshot(inst, state, snapshot) }
    })
}

/// `fmi2GetDirectionalDerivative` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetDirectionalDerivative<M: CoSimModel>(
    c: fmi2Component,
    _v_unknown: *const fmi2ValueReference,
    _n_unknown: usize,
    _v_known: *const fmi2ValueReference,
    _n_known: usize,
    _dv_known: *const fmi2Real,
    _dv_unknown: *mut fmi2Real,
) -> fmi2Status {
    guard::<M>(c, Func::GetDirectionalDerivative, |_| {
        err("directional derivatives are not provided (providesDirectionalDerivative=false)")
    })
}

/// `fmi2SetRealInputDerivatives` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2SetRealInputDerivatives<M: CoSimModel>(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _n: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    guard::<M>(c, Func::SetRealInputDerivatives, |_| {
        err("input derivatives are not supported (canInterpolateInputs=false): inputs are held over a step")
    })
}

/// `fmi2GetRealOutputDerivatives` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetRealOutputDerivatives<M: CoSimModel>(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _n: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    guard::<M>(c, Func::GetRealOutputDerivatives, |_| {
        err("output derivatives are not provided (maxOutputDerivativeOrder=0)")
    })
}

/// `fmi2DoStep` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2DoStep<M: CoSimModel>(
    c: fmi2Component,
    current_communication_point: fmi2Real,
    step_size: fmi2Real,
    _no_set_fmu_state_prior: fmi2Boolean,
) -> fmi2Status {
    guard::<M>(c, Func::DoStep, |inst| {
        let (t, h) = (current_communication_point, step_size);
        let now = inst.current.time;
        if !(h.is_finite() && h > 0.0) {
            return err(format!("communicationStepSize {h} must be finite and > 0"));
        }
        let tolerance = 1e-9 * now.abs().max(1.0);
        if !t.is_finite() || (t - now).abs() > tolerance {
            return err(format!(
                "currentCommunicationPoint {t} is not the FMU's current time {now}"
            ));
        }
        if let Some(stop) = inst.current.stop_time {
            if t + h > stop + 1e-9 * stop.abs().max(1.0) {
                return err(format!("the step to {} would pass stopTime {stop}", t + h));
            }
        }
        inst.current.model.do_step(t, h)?;
        inst.current.time = t + h;
        Ok(FMI2_OK)
    })
}

/// `fmi2CancelStep` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2CancelStep<M: CoSimModel>(c: fmi2Component) -> fmi2Status {
    guard::<M>(c, Func::CancelStep, |_| {
        err("no asynchronous step to cancel")
    })
}

/// `fmi2GetStatus` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetStatus<M: CoSimModel>(
    c: fmi2Component,
    _kind: fmi2StatusKind,
    _value: *mut fmi2Status,
) -> fmi2Status {
    guard::<M>(c, Func::GetStatus, |_| {
        err("fmi2GetStatus: steps are synchronous, there is no step status to report")
    })
}

/// `fmi2GetRealStatus` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetRealStatus<M: CoSimModel>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    guard::<M>(c, Func::GetRealStatus, |inst| {
        if kind != FMI2_LAST_SUCCESSFUL_TIME {
            return err(format!("status kind {kind} is not available as a Real"));
        }
        if value.is_null() {
            return err("value is NULL");
        }
        // SAFETY: non-null.
        unsafe { *value = inst.current.time };
        Ok(FMI2_OK)
    })
}

/// `fmi2GetIntegerStatus` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetIntegerStatus<M: CoSimModel>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    _value: *mut fmi2Integer,
) -> fmi2Status {
    guard::<M>(c, Func::GetIntegerStatus, |_| {
        err(format!("status kind {kind} is not available as an Integer"))
    })
}

/// `fmi2GetBooleanStatus` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetBooleanStatus<M: CoSimModel>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    guard::<M>(c, Func::GetBooleanStatus, |_| {
        if kind != FMI2_TERMINATED {
            return err(format!("status kind {kind} is not available as a Boolean"));
        }
        if value.is_null() {
            return err("value is NULL");
        }
        // SAFETY: non-null. The model never asks to terminate early.
        unsafe { *value = 0 };
        Ok(FMI2_OK)
    })
}

/// `fmi2GetStringStatus` for model `M`.
///
/// # Safety
/// Pointer arguments must be valid as the FMI 2.0 standard requires.
pub unsafe fn fmi2GetStringStatus<M: CoSimModel>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    _value: *mut fmi2String,
) -> fmi2Status {
    guard::<M>(c, Func::GetStringStatus, |_| {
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
