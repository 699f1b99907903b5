//! The C types of `fmi3PlatformTypes.h` and `fmi3FunctionTypes.h`, declared by hand so that
//! neither the FMU nor an importer built on these declarations needs bindgen.
#![allow(non_camel_case_types, non_snake_case)]

use std::ffi::{c_char, c_int, c_void};

/// An instance of an FMU, opaque to the importer.
pub type fmi3Instance = *mut c_void;
/// The importer's pointer handed back in callbacks.
pub type fmi3InstanceEnvironment = *mut c_void;
/// A saved FMU state, opaque to the importer.
pub type fmi3FMUState = *mut c_void;
/// A value reference.
pub type fmi3ValueReference = u32;
/// `fmi3Float32`.
pub type fmi3Float32 = f32;
/// `fmi3Float64`.
pub type fmi3Float64 = f64;
/// `fmi3Int8`.
pub type fmi3Int8 = i8;
/// `fmi3UInt8`.
pub type fmi3UInt8 = u8;
/// `fmi3Int16`.
pub type fmi3Int16 = i16;
/// `fmi3UInt16`.
pub type fmi3UInt16 = u16;
/// `fmi3Int32`.
pub type fmi3Int32 = i32;
/// `fmi3UInt32`.
pub type fmi3UInt32 = u32;
/// `fmi3Int64`.
pub type fmi3Int64 = i64;
/// `fmi3UInt64`.
pub type fmi3UInt64 = u64;
/// `fmi3Boolean`: C's `bool`, one byte. Read as a byte (any nonzero value is true) so that no
/// value an importer passes is undefined behaviour; written as 0 or 1.
pub type fmi3Boolean = u8;
/// `fmi3Char`.
pub type fmi3Char = c_char;
/// `fmi3String`: a NUL-terminated string.
pub type fmi3String = *const fmi3Char;
/// `fmi3Byte`.
pub type fmi3Byte = u8;
/// `fmi3Binary`.
pub type fmi3Binary = *const fmi3Byte;
/// `fmi3Clock`: C's `bool`, read as a byte.
pub type fmi3Clock = u8;

/// `fmi3Status` as a plain integer, so that no value is undefined behaviour.
pub type fmi3Status = c_int;
/// All is well.
pub const FMI3_OK: fmi3Status = 0;
/// Things are not quite right, but the computation can continue.
pub const FMI3_WARNING: fmi3Status = 1;
/// The call was not carried out.
pub const FMI3_DISCARD: fmi3Status = 2;
/// The call failed; this FMU leaves the instance as it was before the call.
pub const FMI3_ERROR: fmi3Status = 3;
/// The instance is unusable.
pub const FMI3_FATAL: fmi3Status = 4;

/// `fmi3DependencyKind`.
pub type fmi3DependencyKind = c_int;
/// The output does not depend on the input.
pub const FMI3_INDEPENDENT: fmi3DependencyKind = 0;
/// Depends with a constant factor.
pub const FMI3_CONSTANT: fmi3DependencyKind = 1;
/// Depends with a factor fixed after initialization.
pub const FMI3_FIXED: fmi3DependencyKind = 2;
/// Depends with a factor that changes only at events or by tunable parameters.
pub const FMI3_TUNABLE: fmi3DependencyKind = 3;
/// Depends with a factor that changes only at events.
pub const FMI3_DISCRETE: fmi3DependencyKind = 4;
/// Depends in a general way.
pub const FMI3_DEPENDENT: fmi3DependencyKind = 5;

/// `fmi3IntervalQualifier`.
pub type fmi3IntervalQualifier = c_int;

/// `fmi3LogMessageCallback`: `message` is plain text (no format directives).
pub type fmi3LogMessageCallback = Option<
    unsafe extern "C" fn(
        instanceEnvironment: fmi3InstanceEnvironment,
        status: fmi3Status,
        category: fmi3String,
        message: fmi3String,
    ),
>;
/// `fmi3IntermediateUpdateCallback` (never called: the FMU has no intermediate updates).
pub type fmi3IntermediateUpdateCallback = Option<
    unsafe extern "C" fn(
        instanceEnvironment: fmi3InstanceEnvironment,
        intermediateUpdateTime: fmi3Float64,
        intermediateVariableSetRequested: fmi3Boolean,
        intermediateVariableGetAllowed: fmi3Boolean,
        intermediateStepFinished: fmi3Boolean,
        canReturnEarly: fmi3Boolean,
        earlyReturnRequested: *mut fmi3Boolean,
        earlyReturnTime: *mut fmi3Float64,
    ),
>;
/// `fmi3ClockUpdateCallback` (Scheduled Execution, not provided).
pub type fmi3ClockUpdateCallback =
    Option<unsafe extern "C" fn(instanceEnvironment: fmi3InstanceEnvironment)>;
/// `fmi3LockPreemptionCallback` (Scheduled Execution, not provided).
pub type fmi3LockPreemptionCallback = Option<unsafe extern "C" fn()>;
/// `fmi3UnlockPreemptionCallback` (Scheduled Execution, not provided).
pub type fmi3UnlockPreemptionCallback = Option<unsafe extern "C" fn()>;

/// The version string returned by `fmi3GetVersion`.
pub const VERSION: &std::ffi::CStr = c"3.0";
