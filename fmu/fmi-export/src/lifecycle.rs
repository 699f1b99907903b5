//! The life-cycle states of an instance, shared by both FMI versions, the instance
//! ([`crate::instance`]) and its saved FMU states ([`crate::snapshot`]).

/// The life-cycle states of both FMI versions' Co-Simulation state machines, each one bit, so
/// that a call table is one mask per function. A version names them its own way
/// ([`crate::instance::Version::state_name`]); the states it does not have are never entered.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u16)]
pub enum State {
    /// After instantiation or reset.
    Instantiated = 1 << 0,
    /// FMI 3.0 configuration mode (structural parameters; never entered: the models have none).
    ConfigurationMode = 1 << 1,
    /// Between entering and exiting initialization mode.
    InitializationMode = 1 << 2,
    /// FMI 3.0 event mode (never entered: the models have no events).
    EventMode = 1 << 3,
    /// Ready for a step: FMI 2.0 `StepComplete`, FMI 3.0 `StepMode`.
    StepMode = 1 << 4,
    /// FMI 2.0: an asynchronous step is running (never entered: steps are synchronous).
    StepInProgress = 1 << 5,
    /// FMI 2.0: a step failed (never entered: a failed step leaves the instance as it was).
    StepFailed = 1 << 6,
    /// FMI 2.0: a step was cancelled (never entered).
    StepCanceled = 1 << 7,
    /// FMI 3.0: inside the intermediate-update callback (never entered).
    IntermediateUpdateMode = 1 << 8,
    /// FMI 3.0: reconfiguration mode (never entered).
    ReconfigurationMode = 1 << 9,
    /// After terminate.
    Terminated = 1 << 10,
    /// FMI 2.0: after an internal error, where only getters, FMU states, reset and free remain
    /// (FMI 3.0 goes to Terminated instead).
    Error = 1 << 11,
    /// Unusable.
    Fatal = 1 << 12,
}

impl State {
    /// Every state.
    pub const ALL: [State; 13] = [
        Self::Instantiated,
        Self::ConfigurationMode,
        Self::InitializationMode,
        Self::EventMode,
        Self::StepMode,
        Self::StepInProgress,
        Self::StepFailed,
        Self::StepCanceled,
        Self::IntermediateUpdateMode,
        Self::ReconfigurationMode,
        Self::Terminated,
        Self::Error,
        Self::Fatal,
    ];

    /// The state's bit.
    pub const fn bit(self) -> u16 {
        self as u16
    }

    /// A stable code for serialization.
    pub fn code(self) -> u32 {
        u32::from(self.bit())
    }

    /// The state of a code written by [`State::code`].
    pub fn from_code(code: u32) -> Option<Self> {
        Self::ALL.into_iter().find(|s| s.code() == code)
    }

    /// Whether the model has been initialized (fixed parameters are locked).
    pub fn initialized(self) -> bool {
        !matches!(
            self,
            Self::Instantiated | Self::ConfigurationMode | Self::InitializationMode
        )
    }
}
