//! What is particular to FMI 2.0: the C types, the call-sequence table and the functions that
//! [`export_fmi2`](crate::export_fmi2) exports for one model. Everything else is the
//! version-independent layer of this crate.

pub mod api;
pub mod machine;
pub mod types;

pub use machine::Fmi2;

/// Exports every function of `fmi2Functions.h` for the model type `$model`, under the standard C
/// names: the Co-Simulation API, and the Model Exchange functions, each of which returns
/// fmi2Error with a message (so that importers which bind every function load the library). Use
/// it once per shared library.
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty) => {
        mod fmi2_exports {
            #![allow(non_snake_case, clippy::missing_safety_doc)]
            use $crate::fmi2::api;
            use $crate::fmi2::types::*;
            type M = $model;

            /// `fmi2GetTypesPlatform`: "default".
            #[no_mangle]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const std::ffi::c_char {
                api::fmi2GetTypesPlatform()
            }
            /// `fmi2GetVersion`: "2.0".
            #[no_mangle]
            pub extern "C" fn fmi2GetVersion() -> *const std::ffi::c_char {
                api::fmi2GetVersion()
            }
            /// `fmi2Instantiate`; returns NULL (with a logged message) on a bad argument.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: fmi2String,
                ty: fmi2Type,
                guid: fmi2String,
                resources: fmi2String,
                functions: *const fmi2CallbackFunctions,
                visible: fmi2Boolean,
                logging_on: fmi2Boolean,
            ) -> fmi2Component {
                api::fmi2Instantiate::<M>(name, ty, guid, resources, functions, visible, logging_on)
            }
            /// `fmi2FreeInstance`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
                api::fmi2FreeInstance::<M>(c)
            }
            /// `fmi2SetDebugLogging`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: fmi2Component,
                on: fmi2Boolean,
                n: usize,
                categories: *const fmi2String,
            ) -> fmi2Status {
                api::fmi2SetDebugLogging::<M>(c, on, n, categories)
            }
            /// `fmi2SetupExperiment`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: fmi2Component,
                tol_defined: fmi2Boolean,
                tol: fmi2Real,
                start: fmi2Real,
                stop_defined: fmi2Boolean,
                stop: fmi2Real,
            ) -> fmi2Status {
                api::fmi2SetupExperiment::<M>(c, tol_defined, tol, start, stop_defined, stop)
            }
            /// `fmi2EnterInitializationMode`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
                api::fmi2EnterInitializationMode::<M>(c)
            }
            /// `fmi2ExitInitializationMode`: validates every parameter.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
                api::fmi2ExitInitializationMode::<M>(c)
            }
            /// `fmi2Terminate`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
                api::fmi2Terminate::<M>(c)
            }
            /// `fmi2Reset`: back to the state right after instantiation.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
                api::fmi2Reset::<M>(c)
            }
            /// `fmi2GetReal`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Real,
            ) -> fmi2Status {
                api::fmi2GetReal::<M>(c, vr, n, v)
            }
            /// `fmi2GetInteger`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Integer,
            ) -> fmi2Status {
                api::fmi2GetInteger::<M>(c, vr, n, v)
            }
            /// `fmi2GetBoolean`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2Boolean,
            ) -> fmi2Status {
                api::fmi2GetBoolean::<M>(c, vr, n, v)
            }
            /// `fmi2GetString`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *mut fmi2String,
            ) -> fmi2Status {
                api::fmi2GetString::<M>(c, vr, n, v)
            }
            /// `fmi2SetReal`: all values or none.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetReal(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Real,
            ) -> fmi2Status {
                api::fmi2SetReal::<M>(c, vr, n, v)
            }
            /// `fmi2SetInteger`: all values or none.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Integer,
            ) -> fmi2Status {
                api::fmi2SetInteger::<M>(c, vr, n, v)
            }
            /// `fmi2SetBoolean`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2Boolean,
            ) -> fmi2Status {
                api::fmi2SetBoolean::<M>(c, vr, n, v)
            }
            /// `fmi2SetString`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetString(
                c: fmi2Component,
                vr: *const fmi2ValueReference,
                n: usize,
                v: *const fmi2String,
            ) -> fmi2Status {
                api::fmi2SetString::<M>(c, vr, n, v)
            }
            /// `fmi2GetFMUstate`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetFMUstate(
                c: fmi2Component,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                api::fmi2GetFMUstate::<M>(c, s)
            }
            /// `fmi2SetFMUstate`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetFMUstate(
                c: fmi2Component,
                s: fmi2FMUstate,
            ) -> fmi2Status {
                api::fmi2SetFMUstate::<M>(c, s)
            }
            /// `fmi2FreeFMUstate`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2FreeFMUstate(
                c: fmi2Component,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                api::fmi2FreeFMUstate::<M>(c, s)
            }
            /// `fmi2SerializedFMUstateSize`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: fmi2Component,
                s: fmi2FMUstate,
                size: *mut usize,
            ) -> fmi2Status {
                api::fmi2SerializedFMUstateSize::<M>(c, s, size)
            }
            /// `fmi2SerializeFMUstate`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: fmi2Component,
                s: fmi2FMUstate,
                buf: *mut fmi2Byte,
                size: usize,
            ) -> fmi2Status {
                api::fmi2SerializeFMUstate::<M>(c, s, buf, size)
            }
            /// `fmi2DeSerializeFMUstate`: checks magic, version, checksum and GUID.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: fmi2Component,
                buf: *const fmi2Byte,
                size: usize,
                s: *mut fmi2FMUstate,
            ) -> fmi2Status {
                api::fmi2DeSerializeFMUstate::<M>(c, buf, size, s)
            }
            /// `fmi2GetDirectionalDerivative`: not provided, returns fmi2Error.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: fmi2Component,
                _vu: *const fmi2ValueReference,
                _nu: usize,
                _vk: *const fmi2ValueReference,
                _nk: usize,
                _dk: *const fmi2Real,
                _du: *mut fmi2Real,
            ) -> fmi2Status {
                api::fmi2GetDirectionalDerivative::<M>(c)
            }
            /// `fmi2SetRealInputDerivatives`: not supported, returns fmi2Error.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: fmi2Component,
                _vr: *const fmi2ValueReference,
                _n: usize,
                _order: *const fmi2Integer,
                _v: *const fmi2Real,
            ) -> fmi2Status {
                api::fmi2SetRealInputDerivatives::<M>(c)
            }
            /// `fmi2GetRealOutputDerivatives`: not provided, returns fmi2Error.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: fmi2Component,
                _vr: *const fmi2ValueReference,
                _n: usize,
                _order: *const fmi2Integer,
                _v: *mut fmi2Real,
            ) -> fmi2Status {
                api::fmi2GetRealOutputDerivatives::<M>(c)
            }
            /// `fmi2DoStep`.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2DoStep(
                c: fmi2Component,
                t: fmi2Real,
                h: fmi2Real,
                no_prior: fmi2Boolean,
            ) -> fmi2Status {
                api::fmi2DoStep::<M>(c, t, h, no_prior)
            }
            /// `fmi2CancelStep`: steps are synchronous, returns fmi2Error.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
                api::fmi2CancelStep::<M>(c)
            }
            /// `fmi2GetStatus`: steps are synchronous, returns fmi2Error.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStatus(
                c: fmi2Component,
                _kind: fmi2StatusKind,
                _v: *mut fmi2Status,
            ) -> fmi2Status {
                api::fmi2GetStatus::<M>(c)
            }
            /// `fmi2GetRealStatus`: fmi2LastSuccessfulTime.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetRealStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                v: *mut fmi2Real,
            ) -> fmi2Status {
                api::fmi2GetRealStatus::<M>(c, kind, v)
            }
            /// `fmi2GetIntegerStatus`: nothing to report, returns fmi2Error.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                _v: *mut fmi2Integer,
            ) -> fmi2Status {
                api::fmi2GetIntegerStatus::<M>(c, kind)
            }
            /// `fmi2GetBooleanStatus`: fmi2Terminated (always false).
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                v: *mut fmi2Boolean,
            ) -> fmi2Status {
                api::fmi2GetBooleanStatus::<M>(c, kind, v)
            }
            /// `fmi2GetStringStatus`: nothing to report, returns fmi2Error.
            #[no_mangle]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: fmi2Component,
                kind: fmi2StatusKind,
                _v: *mut fmi2String,
            ) -> fmi2Status {
                api::fmi2GetStringStatus::<M>(c, kind)
            }
            /// Model Exchange: not provided, returns fmi2Error.
            #[no_mangle]
            pub extern "C" fn fmi2EnterEventMode(c: fmi2Component) -> fmi2Status {
                api::model_exchange::<M>(c, "fmi2EnterEventMode")
            }
            /// Model Exchange: not provided, returns fmi2Error.
            #[no_mangle]
            pub extern "C" fn fmi2NewDiscreteStates(
                c: fmi2Component,
                _info: *mut std::ffi::c_void,
            ) -> fmi2Status {
                api::model_exchange::<M>(c, "fmi2NewDiscreteStates")
            }
            /// Model Exchange: not provided, returns fmi2Error.
            #[no_mangle]
            pub extern "C" fn fmi2EnterContinuousTimeMode(c: fmi2Component) -> fmi2Status {
                api::model_exchange::<M>(c, "fmi2EnterContinuousTimeMode")
            }
            /// Model Exchange: not provided, returns fmi2Error.
            #[no_mangle]
            pub extern "C" fn fmi2CompletedIntegratorStep(
                c: fmi2Component,
                _no_prior: fmi2Boolean,
                _enter_event_mode: *mut fmi2Boolean,
                _terminate: *mut fmi2Boolean,
            ) -> fmi2Status {
                api::model_exchange::<M>(c, "fmi2CompletedIntegratorStep")
            }
            /// Model Exchange: not provided, returns fmi2Error.
            #[no_mangle]
            pub extern "C" fn fmi2SetTime(c: fmi2Component, _time: fmi2Real) -> fmi2Status {
                api::model_exchange::<M>(c, "fmi2SetTime")
            }
            /// Model Exchange: not provided, returns fmi2Error.
            #[no_mangle]
            pub extern "C" fn fmi2SetContinuousStates(
                c: fmi2Component,
                _x: *const fmi2Real,
                _n: usize,
            ) -> fmi2Status {
                api::model_exchange::<M>(c, "fmi2SetContinuousStates")
            }
            /// Model Exchange: not provided, returns fmi2Error.
            #[no_mangle]
            pub extern "C" fn fmi2GetDerivatives(
                c: fmi2Component,
                _dx: *mut fmi2Real,
                _n: usize,
            ) -> fmi2Status {
                api::model_exchange::<M>(c, "fmi2GetDerivatives")
            }
            /// Model Exchange: not provided, returns fmi2Error.
            #[no_mangle]
            pub extern "C" fn fmi2GetEventIndicators(
                c: fmi2Component,
                _z: *mut fmi2Real,
                _n: usize,
            ) -> fmi2Status {
                api::model_exchange::<M>(c, "fmi2GetEventIndicators")
            }
            /// Model Exchange: not provided, returns fmi2Error.
            #[no_mangle]
            pub extern "C" fn fmi2GetContinuousStates(
                c: fmi2Component,
                _x: *mut fmi2Real,
                _n: usize,
            ) -> fmi2Status {
                api::model_exchange::<M>(c, "fmi2GetContinuousStates")
            }
            /// Model Exchange: not provided, returns fmi2Error.
            #[no_mangle]
            pub extern "C" fn fmi2GetNominalsOfContinuousStates(
                c: fmi2Component,
                _x: *mut fmi2Real,
                _n: usize,
            ) -> fmi2Status {
                api::model_exchange::<M>(c, "fmi2GetNominalsOfContinuousStates")
            }
        }
    };
}
