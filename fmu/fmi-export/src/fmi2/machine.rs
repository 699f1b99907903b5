//! The FMI 2.0 Co-Simulation state machine (FMI 2.0.4, section 4.2.4) as one bit mask of
//! [`State`]s per function, and the [`Version`] that the version-independent layer uses.

use super::types::*;
use crate::instance::{State, Status, Version};
use std::ffi::CStr;

const INST: u16 = State::Instantiated.bit();
const INIT: u16 = State::InitializationMode.bit();
const DONE: u16 = State::StepMode.bit();
const BUSY: u16 = State::StepInProgress.bit();
const FAIL: u16 = State::StepFailed.bit();
const CANC: u16 = State::StepCanceled.bit();
const TERM: u16 = State::Terminated.bit();
const ERR: u16 = State::Error.bit();
const FATAL: u16 = State::Fatal.bit();

/// The FMI 2.0 functions that take an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Func {
    SetDebugLogging,
    FreeInstance,
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal,
    GetInteger,
    GetBoolean,
    GetString,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    GetFMUstate,
    SetFMUstate,
    FreeFMUstate,
    SerializedFMUstateSize,
    SerializeFMUstate,
    DeSerializeFMUstate,
    GetDirectionalDerivative,
    SetRealInputDerivatives,
    GetRealOutputDerivatives,
    DoStep,
    CancelStep,
    GetStatus,
    GetRealStatus,
    GetIntegerStatus,
    GetBooleanStatus,
    GetStringStatus,
    /// The Model Exchange functions, exported so that importers binding every function load
    /// the library; each returns fmi2Error in every state.
    ModelExchange,
}

/// Every function with its C name and the states in which it may be called.
pub const CALL_TABLE: [(Func, &str, u16); 32] = {
    use Func::*;
    let all_but_fatal = INST | INIT | DONE | BUSY | FAIL | CANC | TERM | ERR;
    let state_fns = INST | INIT | DONE | FAIL | CANC | TERM | ERR;
    let getters = INIT | DONE | FAIL | CANC | TERM | ERR;
    let status = DONE | BUSY | FAIL | CANC | TERM;
    [
        (SetDebugLogging, "fmi2SetDebugLogging", all_but_fatal),
        (FreeInstance, "fmi2FreeInstance", all_but_fatal | FATAL),
        (SetupExperiment, "fmi2SetupExperiment", INST),
        (EnterInitializationMode, "fmi2EnterInitializationMode", INST),
        (ExitInitializationMode, "fmi2ExitInitializationMode", INIT),
        (Terminate, "fmi2Terminate", DONE | FAIL | CANC),
        (Reset, "fmi2Reset", state_fns),
        (GetReal, "fmi2GetReal", getters),
        (GetInteger, "fmi2GetInteger", getters),
        (GetBoolean, "fmi2GetBoolean", getters),
        (GetString, "fmi2GetString", getters),
        (SetReal, "fmi2SetReal", INST | INIT | DONE),
        (SetInteger, "fmi2SetInteger", INST | INIT | DONE),
        (SetBoolean, "fmi2SetBoolean", INST | INIT | DONE),
        (SetString, "fmi2SetString", INST | INIT | DONE),
        (GetFMUstate, "fmi2GetFMUstate", state_fns),
        (SetFMUstate, "fmi2SetFMUstate", state_fns),
        (FreeFMUstate, "fmi2FreeFMUstate", state_fns),
        (
            SerializedFMUstateSize,
            "fmi2SerializedFMUstateSize",
            state_fns,
        ),
        (SerializeFMUstate, "fmi2SerializeFMUstate", state_fns),
        (DeSerializeFMUstate, "fmi2DeSerializeFMUstate", state_fns),
        (
            GetDirectionalDerivative,
            "fmi2GetDirectionalDerivative",
            getters,
        ),
        (
            SetRealInputDerivatives,
            "fmi2SetRealInputDerivatives",
            INST | INIT | DONE,
        ),
        (
            GetRealOutputDerivatives,
            "fmi2GetRealOutputDerivatives",
            DONE | FAIL | CANC | TERM | ERR,
        ),
        (DoStep, "fmi2DoStep", DONE),
        (CancelStep, "fmi2CancelStep", BUSY),
        (GetStatus, "fmi2GetStatus", status),
        (GetRealStatus, "fmi2GetRealStatus", status),
        (GetIntegerStatus, "fmi2GetIntegerStatus", status),
        (GetBooleanStatus, "fmi2GetBooleanStatus", status),
        (GetStringStatus, "fmi2GetStringStatus", status),
        (ModelExchange, "a Model Exchange function", all_but_fatal),
    ]
};

impl Func {
    /// The C name, e.g. `fmi2DoStep`.
    #[inline]
    pub fn name(self) -> &'static str {
        CALL_TABLE[self as usize].1
    }

    /// Whether the function may be called in `state`.
    #[inline]
    pub fn allowed_in(self, state: State) -> bool {
        CALL_TABLE[self as usize].2 & state.bit() != 0
    }
}

/// FMI 2.0 as seen by the version-independent layer.
#[derive(Debug)]
pub enum Fmi2 {}

/// The importer's logger and its environment pointer.
#[derive(Debug, Clone, Copy)]
pub struct Logger {
    /// The callback (may be absent).
    pub callback: fmi2CallbackLogger,
    /// `componentEnvironment`, handed back with every message.
    pub environment: fmi2ComponentEnvironment,
}

impl Version for Fmi2 {
    const CODE: u8 = 2;
    const NAME: &'static str = "2.0";
    const FAILED: State = State::Error;
    type Logger = Logger;
    type Func = Func;

    fn log(logger: &Logger, instance: &CStr, status: Status, category: &CStr, message: &CStr) {
        if let Some(callback) = logger.callback {
            // SAFETY: the callback was supplied by the importer for this purpose; every string
            // is NUL-terminated and lives for the call, and the message has no '%' directive.
            unsafe {
                callback(
                    logger.environment,
                    instance.as_ptr(),
                    status as fmi2Status,
                    category.as_ptr(),
                    message.as_ptr(),
                )
            }
        }
    }

    #[inline]
    fn func_name(func: Func) -> &'static str {
        func.name()
    }

    #[inline]
    fn allowed(func: Func, state: State) -> bool {
        func.allowed_in(state)
    }

    fn state_name(state: State) -> &'static str {
        match state {
            State::Instantiated => "Instantiated",
            State::InitializationMode => "InitializationMode",
            State::StepMode => "StepComplete",
            State::StepInProgress => "StepInProgress",
            State::StepFailed => "StepFailed",
            State::StepCanceled => "StepCanceled",
            State::Terminated => "Terminated",
            State::Error => "Error",
            State::Fatal => "Fatal",
            _ => "(not an FMI 2.0 state)",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn call_table_rows_follow_the_enum_order() {
        for (i, row) in CALL_TABLE.iter().enumerate() {
            assert_eq!(row.0 as usize, i, "{}", row.1);
        }
    }
}
