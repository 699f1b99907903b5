//! What is particular to FMI 3.0: the C types, the call-sequence table and the functions that
//! [`export_fmi3`](crate::export_fmi3) exports for one model. Everything else is the
//! version-independent layer of this crate.

pub mod api;
pub mod machine;
pub mod types;

pub use machine::Fmi3;

/// Defines exported functions that return fmi3Error with a message (interfaces and capabilities
/// the FMU does not provide). Used by [`export_fmi3`](crate::export_fmi3).
#[doc(hidden)]
#[macro_export]
macro_rules! __fmi3_not_provided {
    ($model:ty; $( fn $name:ident($($arg:ident : $ty:ty),*) => $why:expr; )*) => {
        $(
            #[doc = concat!("`", stringify!($name), "`: not provided, returns fmi3Error with a message.")]
            #[no_mangle]
            pub extern "C" fn $name(instance: fmi3Instance, $($arg: $ty),*) -> fmi3Status {
                api::not_provided::<$model>(instance, stringify!($name), $why)
            }
        )*
    };
}

/// Defines exported getters and setters of types the model has no variables of.
#[doc(hidden)]
#[macro_export]
macro_rules! __fmi3_no_variables {
    ($model:ty; $( $get:ident / $set:ident : $t:ty, $label:literal; )*) => {
        $(
            #[doc = concat!("`", stringify!($get), "`: the model has no ", $label, " variables.")]
            #[no_mangle]
            pub unsafe extern "C" fn $get(
                instance: fmi3Instance,
                vr: *const fmi3ValueReference,
                n_vr: usize,
                _values: *mut $t,
                n_values: usize,
            ) -> fmi3Status {
                api::get_none::<$model>(instance, stringify!($get), $label, vr, n_vr, Some(n_values))
            }
            #[doc = concat!("`", stringify!($set), "`: the model has no ", $label, " variables.")]
            #[no_mangle]
            pub unsafe extern "C" fn $set(
                instance: fmi3Instance,
                vr: *const fmi3ValueReference,
                n_vr: usize,
                _values: *const $t,
                n_values: usize,
            ) -> fmi3Status {
                api::set_none::<$model>(instance, stringify!($set), $label, vr, n_vr, Some(n_values))
            }
        )*
    };
}

/// Exports every function of `fmi3Functions.h` for the model type `$model`, under the standard
/// C names: Co-Simulation as the FMU provides it, and fmi3Error with a message from the
/// functions of the interfaces it does not provide (Model Exchange, Scheduled Execution,
/// clocks, configuration mode, directional and adjoint derivatives, event mode). Use it once per
/// shared library.
#[macro_export]
macro_rules! export_fmi3 {
    ($model:ty) => {
        mod fmi3_exports {
            #![allow(non_snake_case, clippy::missing_safety_doc, clippy::too_many_arguments)]
            use $crate::fmi3::api;
            use $crate::fmi3::types::*;
            type M = $model;

            /// `fmi3GetVersion`: "3.0".
            #[no_mangle]
            pub extern "C" fn fmi3GetVersion() -> *const std::ffi::c_char {
                api::fmi3GetVersion()
            }
            /// `fmi3SetDebugLogging`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetDebugLogging(
                instance: fmi3Instance,
                logging_on: fmi3Boolean,
                n: usize,
                categories: *const fmi3String,
            ) -> fmi3Status {
                api::fmi3SetDebugLogging::<M>(instance, logging_on, n, categories)
            }
            /// `fmi3InstantiateCoSimulation`; returns NULL (with a logged message) on a bad
            /// argument.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
                name: fmi3String,
                token: fmi3String,
                resource_path: fmi3String,
                visible: fmi3Boolean,
                logging_on: fmi3Boolean,
                event_mode_used: fmi3Boolean,
                early_return_allowed: fmi3Boolean,
                required: *const fmi3ValueReference,
                n_required: usize,
                environment: fmi3InstanceEnvironment,
                log_message: fmi3LogMessageCallback,
                intermediate_update: fmi3IntermediateUpdateCallback,
            ) -> fmi3Instance {
                api::fmi3InstantiateCoSimulation::<M>(
                    name,
                    token,
                    resource_path,
                    visible,
                    logging_on,
                    event_mode_used,
                    early_return_allowed,
                    required,
                    n_required,
                    environment,
                    log_message,
                    intermediate_update,
                )
            }
            /// `fmi3InstantiateModelExchange`: not provided, returns NULL with a message.
            #[no_mangle]
            pub extern "C" fn fmi3InstantiateModelExchange(
                _name: fmi3String,
                _token: fmi3String,
                _resource_path: fmi3String,
                _visible: fmi3Boolean,
                _logging_on: fmi3Boolean,
                environment: fmi3InstanceEnvironment,
                log_message: fmi3LogMessageCallback,
            ) -> fmi3Instance {
                api::instantiate_not_provided::<M>(
                    "fmi3InstantiateModelExchange",
                    "Model Exchange",
                    environment,
                    log_message,
                )
            }
            /// `fmi3InstantiateScheduledExecution`: not provided, returns NULL with a message.
            #[no_mangle]
            pub extern "C" fn fmi3InstantiateScheduledExecution(
                _name: fmi3String,
                _token: fmi3String,
                _resource_path: fmi3String,
                _visible: fmi3Boolean,
                _logging_on: fmi3Boolean,
                environment: fmi3InstanceEnvironment,
                log_message: fmi3LogMessageCallback,
                _clock_update: fmi3ClockUpdateCallback,
                _lock: fmi3LockPreemptionCallback,
                _unlock: fmi3UnlockPreemptionCallback,
            ) -> fmi3Instance {
                api::instantiate_not_provided::<M>(
                    "fmi3InstantiateScheduledExecution",
                    "Scheduled Execution",
                    environment,
                    log_message,
                )
            }
            /// `fmi3FreeInstance`.
            #[no_mangle]
            pub extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
                api::fmi3FreeInstance::<M>(instance)
            }
            /// `fmi3EnterInitializationMode`.
            #[no_mangle]
            pub extern "C" fn fmi3EnterInitializationMode(
                instance: fmi3Instance,
                tolerance_defined: fmi3Boolean,
                tolerance: fmi3Float64,
                start_time: fmi3Float64,
                stop_time_defined: fmi3Boolean,
                stop_time: fmi3Float64,
            ) -> fmi3Status {
                api::fmi3EnterInitializationMode::<M>(
                    instance,
                    tolerance_defined,
                    tolerance,
                    start_time,
                    stop_time_defined,
                    stop_time,
                )
            }
            /// `fmi3ExitInitializationMode`: validates every parameter.
            #[no_mangle]
            pub extern "C" fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status {
                api::fmi3ExitInitializationMode::<M>(instance)
            }
            /// `fmi3Terminate`.
            #[no_mangle]
            pub extern "C" fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status {
                api::fmi3Terminate::<M>(instance)
            }
            /// `fmi3Reset`: back to the state right after instantiation.
            #[no_mangle]
            pub extern "C" fn fmi3Reset(instance: fmi3Instance) -> fmi3Status {
                api::fmi3Reset::<M>(instance)
            }
            /// `fmi3GetFloat64`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetFloat64(
                instance: fmi3Instance,
                vr: *const fmi3ValueReference,
                n_vr: usize,
                values: *mut fmi3Float64,
                n_values: usize,
            ) -> fmi3Status {
                api::fmi3GetFloat64::<M>(instance, vr, n_vr, values, n_values)
            }
            /// `fmi3SetFloat64`: all values or none.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetFloat64(
                instance: fmi3Instance,
                vr: *const fmi3ValueReference,
                n_vr: usize,
                values: *const fmi3Float64,
                n_values: usize,
            ) -> fmi3Status {
                api::fmi3SetFloat64::<M>(instance, vr, n_vr, values, n_values)
            }
            /// `fmi3GetInt32`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetInt32(
                instance: fmi3Instance,
                vr: *const fmi3ValueReference,
                n_vr: usize,
                values: *mut fmi3Int32,
                n_values: usize,
            ) -> fmi3Status {
                api::fmi3GetInt32::<M>(instance, vr, n_vr, values, n_values)
            }
            /// `fmi3SetInt32`: all values or none.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetInt32(
                instance: fmi3Instance,
                vr: *const fmi3ValueReference,
                n_vr: usize,
                values: *const fmi3Int32,
                n_values: usize,
            ) -> fmi3Status {
                api::fmi3SetInt32::<M>(instance, vr, n_vr, values, n_values)
            }
            /// `fmi3GetInt64` (the Enumeration variables).
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetInt64(
                instance: fmi3Instance,
                vr: *const fmi3ValueReference,
                n_vr: usize,
                values: *mut fmi3Int64,
                n_values: usize,
            ) -> fmi3Status {
                api::fmi3GetInt64::<M>(instance, vr, n_vr, values, n_values)
            }
            /// `fmi3SetInt64` (the Enumeration variables): all values or none.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetInt64(
                instance: fmi3Instance,
                vr: *const fmi3ValueReference,
                n_vr: usize,
                values: *const fmi3Int64,
                n_values: usize,
            ) -> fmi3Status {
                api::fmi3SetInt64::<M>(instance, vr, n_vr, values, n_values)
            }
            $crate::__fmi3_no_variables! { M;
                fmi3GetFloat32 / fmi3SetFloat32: fmi3Float32, "Float32";
                fmi3GetInt8 / fmi3SetInt8: fmi3Int8, "Int8";
                fmi3GetUInt8 / fmi3SetUInt8: fmi3UInt8, "UInt8";
                fmi3GetInt16 / fmi3SetInt16: fmi3Int16, "Int16";
                fmi3GetUInt16 / fmi3SetUInt16: fmi3UInt16, "UInt16";
                fmi3GetUInt32 / fmi3SetUInt32: fmi3UInt32, "UInt32";
                fmi3GetUInt64 / fmi3SetUInt64: fmi3UInt64, "UInt64";
                fmi3GetBoolean / fmi3SetBoolean: fmi3Boolean, "Boolean";
                fmi3GetString / fmi3SetString: fmi3String, "String";
            }
            /// `fmi3GetBinary`: the model has no Binary variables.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetBinary(
                instance: fmi3Instance,
                vr: *const fmi3ValueReference,
                n_vr: usize,
                _sizes: *mut usize,
                _values: *mut fmi3Binary,
                n_values: usize,
            ) -> fmi3Status {
                api::get_none::<M>(instance, "fmi3GetBinary", "Binary", vr, n_vr, Some(n_values))
            }
            /// `fmi3SetBinary`: the model has no Binary variables.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetBinary(
                instance: fmi3Instance,
                vr: *const fmi3ValueReference,
                n_vr: usize,
                _sizes: *const usize,
                _values: *const fmi3Binary,
                n_values: usize,
            ) -> fmi3Status {
                api::set_none::<M>(instance, "fmi3SetBinary", "Binary", vr, n_vr, Some(n_values))
            }
            /// `fmi3GetClock`: the model has no clocks.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetClock(
                instance: fmi3Instance,
                vr: *const fmi3ValueReference,
                n_vr: usize,
                _values: *mut fmi3Clock,
            ) -> fmi3Status {
                api::get_none::<M>(instance, "fmi3GetClock", "Clock", vr, n_vr, None)
            }
            /// `fmi3SetClock`: the model has no clocks.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SetClock(
                instance: fmi3Instance,
                vr: *const fmi3ValueReference,
                n_vr: usize,
                _values: *const fmi3Clock,
            ) -> fmi3Status {
                api::set_none::<M>(instance, "fmi3SetClock", "Clock", vr, n_vr, None)
            }
            /// `fmi3GetNumberOfVariableDependencies`, from the variable table.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
                instance: fmi3Instance,
                vr: fmi3ValueReference,
                n: *mut usize,
            ) -> fmi3Status {
                api::fmi3GetNumberOfVariableDependencies::<M>(instance, vr, n)
            }
            /// `fmi3GetVariableDependencies`, from the variable table.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetVariableDependencies(
                instance: fmi3Instance,
                dependent: fmi3ValueReference,
                element_indices_of_dependent: *mut usize,
                independents: *mut fmi3ValueReference,
                element_indices_of_independents: *mut usize,
                dependency_kinds: *mut fmi3DependencyKind,
                n: usize,
            ) -> fmi3Status {
                api::fmi3GetVariableDependencies::<M>(
                    instance,
                    dependent,
                    element_indices_of_dependent,
                    independents,
                    element_indices_of_independents,
                    dependency_kinds,
                    n,
                )
            }
            /// `fmi3GetFMUState`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3GetFMUState(
                instance: fmi3Instance,
                state: *mut fmi3FMUState,
            ) -> fmi3Status {
                api::fmi3GetFMUState::<M>(instance, state)
            }
            /// `fmi3SetFMUState`.
            #[no_mangle]
            pub extern "C" fn fmi3SetFMUState(
                instance: fmi3Instance,
                state: fmi3FMUState,
            ) -> fmi3Status {
                api::fmi3SetFMUState::<M>(instance, state)
            }
            /// `fmi3FreeFMUState`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3FreeFMUState(
                instance: fmi3Instance,
                state: *mut fmi3FMUState,
            ) -> fmi3Status {
                api::fmi3FreeFMUState::<M>(instance, state)
            }
            /// `fmi3SerializedFMUStateSize`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
                instance: fmi3Instance,
                state: fmi3FMUState,
                size: *mut usize,
            ) -> fmi3Status {
                api::fmi3SerializedFMUStateSize::<M>(instance, state, size)
            }
            /// `fmi3SerializeFMUState`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3SerializeFMUState(
                instance: fmi3Instance,
                state: fmi3FMUState,
                buffer: *mut fmi3Byte,
                size: usize,
            ) -> fmi3Status {
                api::fmi3SerializeFMUState::<M>(instance, state, buffer, size)
            }
            /// `fmi3DeserializeFMUState`: checks magic, version, checksum, FMI version and
            /// token.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3DeserializeFMUState(
                instance: fmi3Instance,
                buffer: *const fmi3Byte,
                size: usize,
                state: *mut fmi3FMUState,
            ) -> fmi3Status {
                api::fmi3DeserializeFMUState::<M>(instance, buffer, size, state)
            }
            /// `fmi3DoStep`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi3DoStep(
                instance: fmi3Instance,
                t: fmi3Float64,
                h: fmi3Float64,
                no_prior: fmi3Boolean,
                event_handling_needed: *mut fmi3Boolean,
                terminate_simulation: *mut fmi3Boolean,
                early_return: *mut fmi3Boolean,
                last_successful_time: *mut fmi3Float64,
            ) -> fmi3Status {
                api::fmi3DoStep::<M>(
                    instance,
                    t,
                    h,
                    no_prior,
                    event_handling_needed,
                    terminate_simulation,
                    early_return,
                    last_successful_time,
                )
            }
            $crate::__fmi3_not_provided! { M;
                fn fmi3EnterEventMode() =>
                    "event mode is not used: the FMU has no events (hasEventMode=false)";
                fn fmi3GetDirectionalDerivative(
                    _unknowns: *const fmi3ValueReference, _n_unknowns: usize,
                    _knowns: *const fmi3ValueReference, _n_knowns: usize,
                    _seed: *const fmi3Float64, _n_seed: usize,
                    _sensitivity: *mut fmi3Float64, _n_sensitivity: usize) =>
                    "directional derivatives are not provided (providesDirectionalDerivatives=false)";
                fn fmi3GetAdjointDerivative(
                    _unknowns: *const fmi3ValueReference, _n_unknowns: usize,
                    _knowns: *const fmi3ValueReference, _n_knowns: usize,
                    _seed: *const fmi3Float64, _n_seed: usize,
                    _sensitivity: *mut fmi3Float64, _n_sensitivity: usize) =>
                    "adjoint derivatives are not provided (providesAdjointDerivatives=false)";
                fn fmi3EnterConfigurationMode() =>
                    "configuration mode is not provided: the FMU has no structural parameters";
                fn fmi3ExitConfigurationMode() =>
                    "configuration mode is not provided: the FMU has no structural parameters";
                fn fmi3GetIntervalDecimal(_vr: *const fmi3ValueReference, _n: usize,
                    _intervals: *mut fmi3Float64, _qualifiers: *mut fmi3IntervalQualifier) =>
                    "clocks are not provided: the FMU has none";
                fn fmi3GetIntervalFraction(_vr: *const fmi3ValueReference, _n: usize,
                    _counters: *mut fmi3UInt64, _resolutions: *mut fmi3UInt64,
                    _qualifiers: *mut fmi3IntervalQualifier) =>
                    "clocks are not provided: the FMU has none";
                fn fmi3GetShiftDecimal(_vr: *const fmi3ValueReference, _n: usize,
                    _shifts: *mut fmi3Float64) =>
                    "clocks are not provided: the FMU has none";
                fn fmi3GetShiftFraction(_vr: *const fmi3ValueReference, _n: usize,
                    _counters: *mut fmi3UInt64, _resolutions: *mut fmi3UInt64) =>
                    "clocks are not provided: the FMU has none";
                fn fmi3SetIntervalDecimal(_vr: *const fmi3ValueReference, _n: usize,
                    _intervals: *const fmi3Float64) =>
                    "clocks are not provided: the FMU has none";
                fn fmi3SetIntervalFraction(_vr: *const fmi3ValueReference, _n: usize,
                    _counters: *const fmi3UInt64, _resolutions: *const fmi3UInt64) =>
                    "clocks are not provided: the FMU has none";
                fn fmi3SetShiftDecimal(_vr: *const fmi3ValueReference, _n: usize,
                    _shifts: *const fmi3Float64) =>
                    "clocks are not provided: the FMU has none";
                fn fmi3SetShiftFraction(_vr: *const fmi3ValueReference, _n: usize,
                    _counters: *const fmi3UInt64, _resolutions: *const fmi3UInt64) =>
                    "clocks are not provided: the FMU has none";
                fn fmi3EvaluateDiscreteStates() =>
                    "the FMU has no discrete states or events";
                fn fmi3UpdateDiscreteStates(_discrete_states_need_update: *mut fmi3Boolean,
                    _terminate_simulation: *mut fmi3Boolean,
                    _nominals_changed: *mut fmi3Boolean, _values_changed: *mut fmi3Boolean,
                    _next_event_time_defined: *mut fmi3Boolean,
                    _next_event_time: *mut fmi3Float64) =>
                    "event mode is not used: the FMU has no events (hasEventMode=false)";
                fn fmi3EnterContinuousTimeMode() =>
                    "Model Exchange is not provided: this is a Co-Simulation FMU";
                fn fmi3CompletedIntegratorStep(_no_prior: fmi3Boolean,
                    _enter_event_mode: *mut fmi3Boolean, _terminate: *mut fmi3Boolean) =>
                    "Model Exchange is not provided: this is a Co-Simulation FMU";
                fn fmi3SetTime(_time: fmi3Float64) =>
                    "Model Exchange is not provided: this is a Co-Simulation FMU";
                fn fmi3SetContinuousStates(_x: *const fmi3Float64, _n: usize) =>
                    "Model Exchange is not provided: this is a Co-Simulation FMU";
                fn fmi3GetContinuousStateDerivatives(_dx: *mut fmi3Float64, _n: usize) =>
                    "Model Exchange is not provided: this is a Co-Simulation FMU";
                fn fmi3GetEventIndicators(_z: *mut fmi3Float64, _n: usize) =>
                    "Model Exchange is not provided: this is a Co-Simulation FMU";
                fn fmi3GetContinuousStates(_x: *mut fmi3Float64, _n: usize) =>
                    "Model Exchange is not provided: this is a Co-Simulation FMU";
                fn fmi3GetNominalsOfContinuousStates(_x: *mut fmi3Float64, _n: usize) =>
                    "Model Exchange is not provided: this is a Co-Simulation FMU";
                fn fmi3GetNumberOfEventIndicators(_n: *mut usize) =>
                    "Model Exchange is not provided: this is a Co-Simulation FMU";
                fn fmi3GetNumberOfContinuousStates(_n: *mut usize) =>
                    "Model Exchange is not provided: this is a Co-Simulation FMU";
                fn fmi3EnterStepMode() =>
                    "event mode is not used, so the FMU is in Step Mode after initialization";
                fn fmi3GetOutputDerivatives(_vr: *const fmi3ValueReference, _n: usize,
                    _orders: *const fmi3Int32, _values: *mut fmi3Float64, _n_values: usize) =>
                    "output derivatives are not provided (maxOutputDerivativeOrder=0)";
                fn fmi3ActivateModelPartition(_clock: fmi3ValueReference,
                    _activation_time: fmi3Float64) =>
                    "Scheduled Execution is not provided: this is a Co-Simulation FMU";
            }
        }
    };
}
