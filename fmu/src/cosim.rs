//! The FMI-version-independent description of a co-simulation model: its variable table and the
//! operations the FMI layers call. Model code implements [`CoSimModel`] and never sees a C type;
//! the table drives both the get/set dispatch and the generated modelDescription.xml.

use std::fmt;

/// The base type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    /// A 64-bit float.
    Real,
    /// A 32-bit integer.
    Integer,
}

/// What a variable is for (FMI causality).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set by the user before initialization (or between steps, if tunable).
    Parameter,
    /// Set by the importer at each communication point.
    Input,
    /// Computed by the model.
    Output,
}

/// When a variable may change (FMI variability).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    /// Fixed after initialization.
    Fixed,
    /// May change between steps.
    Tunable,
    /// May change at any communication point.
    Continuous,
}

/// One row of a model's variable table.
#[derive(Debug)]
pub struct Variable<A: 'static> {
    /// Name as in the modelDescription.xml; scripts rely on it.
    pub name: &'static str,
    /// Value reference, unique within the model.
    pub vr: u32,
    /// Base type.
    pub var_type: VarType,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// One-line description, with the sign convention where it matters.
    pub description: &'static str,
    /// Unit name (declared in the unit table) or `None` for a quantity without a unit.
    pub unit: Option<&'static str>,
    /// Smallest legal value, if any.
    pub min: Option<f64>,
    /// Largest legal value, if any.
    pub max: Option<f64>,
    /// For an output: the names of the inputs it depends on directly (direct feedthrough).
    pub depends_on: &'static [&'static str],
    /// How the model reads and writes the variable.
    pub access: A,
}

/// A unit and its exponents of the SI base units `(kg, m, s, rad)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UnitDef {
    /// Unit name as used by variables.
    pub name: &'static str,
    /// Exponent of kg.
    pub kg: i32,
    /// Exponent of m.
    pub m: i32,
    /// Exponent of s.
    pub s: i32,
    /// Exponent of rad.
    pub rad: i32,
}

/// A log category that the model declares, with its description.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LogCategory {
    /// Category name.
    pub name: &'static str,
    /// What it reports.
    pub description: &'static str,
}

/// The log categories every FMU of this project declares.
pub const LOG_CATEGORIES: [LogCategory; 3] = [
    LogCategory {
        name: "logStatusError",
        description: "Errors: rejected calls and arguments, with the reason",
    },
    LogCategory {
        name: "logStatusWarning",
        description: "Warnings",
    },
    LogCategory {
        name: "logCalls",
        description: "Every FMI function call, when debug logging is on",
    },
];

/// An error raised by model code; the FMI layer turns it into an error status and a message.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelError(pub String);

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ModelError {}

impl From<crate::error::ParamError> for ModelError {
    fn from(e: crate::error::ParamError) -> Self {
        Self(e.to_string())
    }
}

/// Static facts about a model for its modelDescription.xml.
#[derive(Debug, Clone, Copy)]
pub struct ModelInfo {
    /// `modelName` and `modelIdentifier` (the shared library's file stem).
    pub model_identifier: &'static str,
    /// One-paragraph description.
    pub description: &'static str,
    /// Default experiment: start time in s.
    pub start_time: f64,
    /// Default experiment: stop time in s.
    pub stop_time: f64,
    /// Default experiment: step size in s.
    pub step_size: f64,
}

/// A co-simulation model served by the FMI layers.
///
/// The layers do the bookkeeping common to every model: value-reference lookup, which variables
/// may be set in which state, non-finite checks, atomic batches (a rejected call leaves the model
/// as it was), the call-order table, state envelopes and logging.
pub trait CoSimModel: Clone + Send + 'static {
    /// How a table row reaches the model's data.
    type Access: 'static;

    /// Identifier and default experiment.
    const INFO: ModelInfo;

    /// The variable table.
    fn variables() -> &'static [Variable<Self::Access>];

    /// The units the table uses.
    fn units() -> &'static [UnitDef];

    /// The model right after instantiation: every parameter and input at its start value.
    fn new() -> Self;

    /// Reads a Real variable. Outputs may fail before initialization if parameters are invalid.
    fn get_real(&self, var: &Variable<Self::Access>) -> Result<f64, ModelError>;

    /// Writes a Real parameter or input (the value is finite and the layer checked that it may be
    /// set now).
    fn set_real(&mut self, var: &Variable<Self::Access>, value: f64) -> Result<(), ModelError>;

    /// Reads an Integer variable.
    fn get_integer(&self, var: &Variable<Self::Access>) -> Result<i32, ModelError>;

    /// Writes an Integer parameter or input.
    fn set_integer(&mut self, var: &Variable<Self::Access>, value: i32) -> Result<(), ModelError>;

    /// Checks the tunable parameters after they changed between steps.
    fn validate_tunable(&mut self) -> Result<(), ModelError>;

    /// Checks all parameters and builds the dynamic state at the end of initialization.
    fn exit_initialization(&mut self) -> Result<(), ModelError>;

    /// Advances the model from communication point `t` by `h` seconds (the layer checked `t` and
    /// `h`). On error the model must be unchanged.
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), ModelError>;

    /// Appends the model's complete state to `out`.
    fn serialize(&self, out: &mut Vec<u8>);

    /// Rebuilds a model from bytes written by [`CoSimModel::serialize`] of the same format.
    fn deserialize(bytes: &[u8]) -> Result<Self, ModelError>;

    /// Looks up a variable by value reference and type.
    fn variable(vr: u32, var_type: VarType) -> Option<&'static Variable<Self::Access>> {
        Self::variables()
            .iter()
            .find(|v| v.vr == vr && v.var_type == var_type)
    }

    /// Looks up a variable by name.
    fn variable_by_name(name: &str) -> Option<&'static Variable<Self::Access>> {
        Self::variables().iter().find(|v| v.name == name)
    }

    /// The start value of a parameter or input, as read from [`CoSimModel::new`].
    fn start_value(var: &Variable<Self::Access>) -> Option<f64> {
        let fresh = Self::new();
        match (var.causality, var.var_type) {
            (Causality::Output, _) => None,
            (_, VarType::Real) => fresh.get_real(var).ok(),
            (_, VarType::Integer) => fresh.get_integer(var).ok().map(f64::from),
        }
    }

    /// The model's GUID; override to cache [`CoSimModel::compute_guid`].
    fn guid() -> String {
        Self::compute_guid()
    }

    /// A GUID that changes whenever the table, the units or the identifier change: a name-based
    /// (v5) UUID of their canonical text.
    fn compute_guid() -> String {
        let mut text = format!(
            "{} {} {:?}\n",
            Self::INFO.model_identifier,
            env!("CARGO_PKG_VERSION"),
            Self::units()
        );
        for v in Self::variables() {
            text.push_str(&format!(
                "{} {} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {:?} {}\n",
                v.name,
                v.vr,
                v.var_type,
                v.causality,
                v.variability,
                v.unit,
                v.min,
                v.max,
                Self::start_value(v),
                v.depends_on,
                v.description
            ));
        }
        uuid::Uuid::new_v5(&uuid::Uuid::NAMESPACE_OID, text.as_bytes())
            .braced()
            .to_string()
    }
}
