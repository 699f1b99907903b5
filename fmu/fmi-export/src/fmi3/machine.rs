//! The FMI 3.0 Co-Simulation state machine (FMI 3.0, section 4.2) as one bit mask of [`State`]s
//! per function, and the [`Version`] that the version-independent layer uses.
//!
//! The FMU never enters configuration, event, intermediate-update or reconfiguration mode: it
//! has no structural parameters, no events (`hasEventMode="false"`, so `eventModeUsed = true` is
//! refused at instantiation) and no intermediate updates.

use super::types::*;
use crate::instance::{State, Status, Version};
use std::ffi::CStr;

const INST: u16 = State::Instantiated.bit();
const CONF: u16 = State::ConfigurationMode.bit();
const INIT: u16 = State::InitializationMode.bit();
const EVENT: u16 = State::EventMode.bit();
const STEP: u16 = State::StepMode.bit();
const INTER: u16 = State::IntermediateUpdateMode.bit();
const RECONF: u16 = State::ReconfigurationMode.bit();
const TERM: u16 = State::Terminated.bit();

/// The FMI 3.0 functions that take an instance and that the FMU provides.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[allow(missing_docs)]
pub enum Func {
    SetDebugLogging,
    FreeInstance,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    /// A getter, with its C name (`fmi3GetFloat64`, ...).
    Get(&'static str),
    /// A setter, with its C name (`fmi3SetFloat64`, ...).
    Set(&'static str),
    GetNumberOfVariableDependencies,
    GetVariableDependencies,
    GetFMUState,
    SetFMUState,
    FreeFMUState,
    SerializedFMUStateSize,
    SerializeFMUState,
    DeserializeFMUState,
    DoStep,
    /// A function of an interface or capability the FMU does not provide: it returns
    /// fmi3Error with a message in every state.
    NotProvided(&'static str),
}

/// FMI 3.0's super state "FMU State Settable" (3.0.2, 2.3.1): every state the FMU can be in
/// until it is freed or a call returns fmi3Fatal.
const SETTABLE: u16 = INST | CONF | INIT | EVENT | STEP | INTER | RECONF | TERM;
/// FMI 3.0's super state "Initialized" (2.3.5) of Co-Simulation: after
/// fmi3ExitInitializationMode and before fmi3Terminate.
const INITIALIZED: u16 = EVENT | STEP | RECONF;

/// Each provided function with its C name and the states in which it may be called, cell by
/// cell from the state descriptions of FMI 3.0.2 (2.3 common states, 4.2 Co-Simulation):
///
/// - `fmi3Get{VariableType}`: Instantiated (start values, 2.3.2), Initialization Mode,
///   Event Mode, Step Mode, Intermediate Update Mode (intermediate variables only) and
///   Terminated; not Configuration or Reconfiguration Mode, where only structural parameters
///   are set.
/// - `fmi3Set{VariableType}`: Instantiated, Initialization Mode, Event Mode, Step Mode and
///   Intermediate Update Mode; Configuration and Reconfiguration Mode serve structural
///   parameters only, which these models do not have, and Terminated allows no setter.
/// - `fmi3Terminate`: the super state Initialized; `fmi3DoStep`: Step Mode.
/// - `fmi3GetNumberOfVariableDependencies`, `fmi3GetVariableDependencies`: Step Mode (4.2.1),
///   Event Mode, and before fmi3ExitInitializationMode, where they return the initial
///   dependencies (2.2.10).
/// - `fmi3SetDebugLogging`, `fmi3Reset`, the FMU-state functions: FMU State Settable;
///   `fmi3FreeInstance` in every state, Fatal included.
///
/// FMI 3.0 has no Error state: a call that returns fmi3Error leaves the instance in
/// Terminated by the standard (2.3.1). This layer is stricter about what an error costs: a
/// rejected call changes nothing and the instance stays where it was, so an importer that
/// follows the standard (and calls only what Terminated allows) and one that retries both
/// work. Only an internal error (a caught panic) moves the instance to Terminated.
///
/// Configuration, Event, Intermediate Update and Reconfiguration Mode are never entered (no
/// structural parameters, `hasEventMode="false"`, no intermediate update); their cells follow
/// the standard all the same.
pub const CALL_TABLE: [(Func, &str, u16); 17] = {
    use Func::*;
    let getters = INST | INIT | EVENT | STEP | INTER | TERM;
    let setters = INST | INIT | EVENT | STEP | INTER;
    let dependencies = INST | INIT | EVENT | STEP;
    [
        (SetDebugLogging, "fmi3SetDebugLogging", SETTABLE),
        // Every bit, not only FMI 3.0's states: an instance can always be freed.
        (FreeInstance, "fmi3FreeInstance", u16::MAX),
        (EnterInitializationMode, "fmi3EnterInitializationMode", INST),
        (ExitInitializationMode, "fmi3ExitInitializationMode", INIT),
        (Terminate, "fmi3Terminate", INITIALIZED),
        (Reset, "fmi3Reset", SETTABLE),
        (Get(""), "fmi3Get{VariableType}", getters),
        (Set(""), "fmi3Set{VariableType}", setters),
        (
            GetNumberOfVariableDependencies,
            "fmi3GetNumberOfVariableDependencies",
            dependencies,
        ),
        (
            GetVariableDependencies,
            "fmi3GetVariableDependencies",
            dependencies,
        ),
        (GetFMUState, "fmi3GetFMUState", SETTABLE),
        (SetFMUState, "fmi3SetFMUState", SETTABLE),
        (FreeFMUState, "fmi3FreeFMUState", SETTABLE),
        (
            SerializedFMUStateSize,
            "fmi3SerializedFMUStateSize",
            SETTABLE,
        ),
        (SerializeFMUState, "fmi3SerializeFMUState", SETTABLE),
        (DeserializeFMUState, "fmi3DeserializeFMUState", SETTABLE),
        (DoStep, "fmi3DoStep", STEP),
    ]
};

impl Func {
    /// The function's row of [`CALL_TABLE`] (rows follow the enum's order).
    #[inline]
    fn row(self) -> Option<&'static (Func, &'static str, u16)> {
        use Func::*;
        let index = match self {
            SetDebugLogging => 0,
            FreeInstance => 1,
            EnterInitializationMode => 2,
            ExitInitializationMode => 3,
            Terminate => 4,
            Reset => 5,
            Get(_) => 6,
            Set(_) => 7,
            GetNumberOfVariableDependencies => 8,
            GetVariableDependencies => 9,
            GetFMUState => 10,
            SetFMUState => 11,
            FreeFMUState => 12,
            SerializedFMUStateSize => 13,
            SerializeFMUState => 14,
            DeserializeFMUState => 15,
            DoStep => 16,
            NotProvided(_) => return None,
        };
        Some(&CALL_TABLE[index])
    }

    /// The C name, e.g. `fmi3DoStep`.
    #[inline]
    pub fn name(self) -> &'static str {
        match self {
            Self::NotProvided(name) | Self::Get(name) | Self::Set(name) => name,
            _ => self.row().map_or("fmi3", |r| r.1),
        }
    }

    /// Whether the function may be called in `state`.
    #[inline]
    pub fn allowed_in(self, state: State) -> bool {
        let mask = match self {
            Self::NotProvided(_) => SETTABLE,
            _ => self.row().map_or(0, |r| r.2),
        };
        mask & state.bit() != 0
    }
}

/// FMI 3.0 as seen by the version-independent layer.
#[derive(Debug)]
pub enum Fmi3 {}

/// The importer's logger and its environment pointer.
#[derive(Debug, Clone, Copy)]
pub struct Logger {
    /// The callback (may be absent).
    pub callback: fmi3LogMessageCallback,
    /// `instanceEnvironment`, handed back with every message.
    pub environment: fmi3InstanceEnvironment,
}

impl Version for Fmi3 {
    const CODE: u8 = 3;
    const NAME: &'static str = "3.0";
    const FAILED: State = State::Terminated;
    type Logger = Logger;
    type Func = Func;

    fn log(logger: &Logger, _instance: &CStr, status: Status, category: &CStr, message: &CStr) {
        if let Some(callback) = logger.callback {
            // SAFETY: the callback was supplied by the importer for this purpose; every string
            // is NUL-terminated and lives for the call.
            unsafe {
                callback(
                    logger.environment,
                    status as fmi3Status,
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
            State::ConfigurationMode => "ConfigurationMode",
            State::InitializationMode => "InitializationMode",
            State::EventMode => "EventMode",
            State::StepMode => "StepMode",
            State::IntermediateUpdateMode => "IntermediateUpdateMode",
            State::ReconfigurationMode => "ReconfigurationMode",
            State::Terminated => "Terminated",
            State::Fatal => "Fatal",
            _ => "(not an FMI 3.0 state)",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_provided_function_finds_its_own_row() {
        for row in &CALL_TABLE {
            let found = row.0.row().expect("a row");
            assert_eq!(
                std::mem::discriminant(&found.0),
                std::mem::discriminant(&row.0),
                "{}",
                row.1
            );
        }
    }
}
