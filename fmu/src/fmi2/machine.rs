//! The FMI 2.0 Co-Simulation state machine and the table of which function may be called in
//! which state (FMI 2.0.4, section 4.2.4), as one bit mask per function.

/// States of a Co-Simulation instance, each one bit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u16)]
pub enum State {
    /// After `fmi2Instantiate` or `fmi2Reset`.
    Instantiated = 1 << 0,
    /// Between `fmi2EnterInitializationMode` and `fmi2ExitInitializationMode`.
    InitializationMode = 1 << 1,
    /// Ready for `fmi2DoStep`.
    StepComplete = 1 << 2,
    /// An asynchronous step is running (never entered: steps are synchronous).
    StepInProgress = 1 << 3,
    /// A step failed.
    StepFailed = 1 << 4,
    /// A step was cancelled.
    StepCanceled = 1 << 5,
    /// After `fmi2Terminate`.
    Terminated = 1 << 6,
    /// After an internal error: only reset and free remain.
    Error = 1 << 7,
    /// Unusable.
    Fatal = 1 << 8,
}

impl State {
    /// A stable code for serialization.
    pub fn code(self) -> u32 {
        self as u16 as u32
    }

    /// The state of a code written by [`State::code`].
    pub fn from_code(code: u32) -> Option<Self> {
        [
            Self::Instantiated,
            Self::InitializationMode,
            Self::StepComplete,
            Self::StepInProgress,
            Self::StepFailed,
            Self::StepCanceled,
            Self::Terminated,
            Self::Error,
            Self::Fatal,
        ]
        .into_iter()
        .find(|s| s.code() == code)
    }
}

const INST: u16 = State::Instantiated as u16;
const INIT: u16 = State::InitializationMode as u16;
const DONE: u16 = State::StepComplete as u16;
const BUSY: u16 = State::StepInProgress as u16;
const FAIL: u16 = State::StepFailed as u16;
const CANC: u16 = State::StepCanceled as u16;
const TERM: u16 = State::Terminated as u16;
const ERR: u16 = State::Error as u16;
const FATAL: u16 = State::Fatal as u16;

/// The FMI functions that take an instance.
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
}

/// Every function with its C name and the states in which it may be called.
pub const CALL_TABLE: [(Func, &str, u16); 31] = {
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
    ]
};

impl Func {
    fn row(self) -> &'static (Func, &'static str, u16) {
        CALL_TABLE
            .iter()
            .find(|row| row.0 == self)
            .expect("every function has a row in the call table")
    }

    /// The C name, e.g. `fmi2DoStep`.
    pub fn name(self) -> &'static str {
        self.row().1
    }

    /// Whether the function may be called in `state`.
    pub fn allowed_in(self, state: State) -> bool {
        self.row().2 & state as u16 != 0
    }
}
