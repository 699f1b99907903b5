//! The C types of `fmi2TypesPlatform.h` and `fmi2FunctionTypes.h`, declared by hand so that
//! neither the FMU nor an importer built on these declarations needs bindgen.
#![allow(non_camel_case_types, non_snake_case)]

use std::ffi::{c_char, c_int, c_uint, c_void};

/// An instance of an FMU, opaque to the importer.
pub type fmi2Component = *mut c_void;
/// The importer's pointer handed back in callbacks.
pub type fmi2ComponentEnvironment = *mut c_void;
/// A saved FMU state, opaque to the importer.
pub type fmi2FMUstate = *mut c_void;
/// A value reference.
pub type fmi2ValueReference = c_uint;
/// `fmi2Real`.
pub type fmi2Real = f64;
/// `fmi2Integer`.
pub type fmi2Integer = c_int;
/// `fmi2Boolean` (0 false, 1 true).
pub type fmi2Boolean = c_int;
/// `fmi2Char`.
pub type fmi2Char = c_char;
/// `fmi2String`: a NUL-terminated string.
pub type fmi2String = *const fmi2Char;
/// `fmi2Byte`.
pub type fmi2Byte = c_char;

/// `fmi2Status` as a plain integer, so that no value the importer passes is undefined behaviour.
pub type fmi2Status = c_int;
/// All is well.
pub const FMI2_OK: fmi2Status = 0;
/// Things are not quite right, but the computation can continue.
pub const FMI2_WARNING: fmi2Status = 1;
/// The call was not carried out; the importer may retry with other arguments.
pub const FMI2_DISCARD: fmi2Status = 2;
/// The call failed; this FMU leaves the instance as it was before the call.
pub const FMI2_ERROR: fmi2Status = 3;
/// The instance is unusable.
pub const FMI2_FATAL: fmi2Status = 4;
/// An asynchronous step is still running.
pub const FMI2_PENDING: fmi2Status = 5;

/// `fmi2Type`.
pub type fmi2Type = c_int;
/// Model Exchange.
pub const FMI2_MODEL_EXCHANGE: fmi2Type = 0;
/// Co-Simulation.
pub const FMI2_CO_SIMULATION: fmi2Type = 1;

/// `fmi2StatusKind`.
pub type fmi2StatusKind = c_int;
/// Status of an asynchronous step.
pub const FMI2_DO_STEP_STATUS: fmi2StatusKind = 0;
/// A pending status string.
pub const FMI2_PENDING_STATUS: fmi2StatusKind = 1;
/// The time of the last successful step.
pub const FMI2_LAST_SUCCESSFUL_TIME: fmi2StatusKind = 2;
/// Whether the slave wants to terminate.
pub const FMI2_TERMINATED: fmi2StatusKind = 3;

/// The importer's logger; `message` is a printf format string followed by its arguments.
pub type fmi2CallbackLogger = Option<
    unsafe extern "C" fn(
        componentEnvironment: fmi2ComponentEnvironment,
        instanceName: fmi2String,
        status: fmi2Status,
        category: fmi2String,
        message: fmi2String,
        ...
    ),
>;
/// The importer's `calloc`.
pub type fmi2CallbackAllocateMemory = Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>;
/// The importer's `free`.
pub type fmi2CallbackFreeMemory = Option<unsafe extern "C" fn(*mut c_void)>;
/// Called when an asynchronous step finishes.
pub type fmi2StepFinished = Option<unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status)>;

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct fmi2CallbackFunctions {
    /// Logger.
    pub logger: fmi2CallbackLogger,
    /// Memory allocation (unused by this FMU: it manages its own memory).
    pub allocateMemory: fmi2CallbackAllocateMemory,
    /// Memory release (unused by this FMU).
    pub freeMemory: fmi2CallbackFreeMemory,
    /// Asynchronous step notification (unused: steps are synchronous).
    pub stepFinished: fmi2StepFinished,
    /// Handed back in every callback.
    pub componentEnvironment: fmi2ComponentEnvironment,
}

impl fmi2CallbackFunctions {
    /// Callbacks without a logger, for in-process use where messages are not wanted.
    pub const fn silent() -> Self {
        Self {
            logger: None,
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: std::ptr::null_mut(),
        }
    }
}

/// The platform string returned by `fmi2GetTypesPlatform`.
pub const TYPES_PLATFORM: &std::ffi::CStr = c"default";
/// The version string returned by `fmi2GetVersion`.
pub const VERSION: &std::ffi::CStr = c"2.0";
