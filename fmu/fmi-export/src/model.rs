//! The FMI-version-independent description of a co-simulation model: its variable table and the
//! operations the FMI layers call. Model code implements [`CoSimModel`] and never sees a C type
//! or an FMI version; the table drives the get/set dispatch, the range checks and the generated
//! modelDescription.xml of both versions.

use std::fmt;
use std::sync::OnceLock;

/// The base type of a variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    /// A 64-bit float (FMI 2.0 Real, FMI 3.0 Float64).
    Real,
    /// A 32-bit integer (FMI 2.0 Integer, FMI 3.0 Int32).
    Integer,
    /// A value of an enumeration type (FMI 2.0 Enumeration, set and got as Integer; FMI 3.0
    /// Enumeration, set and got as Int64).
    Enumeration(&'static EnumType),
}

impl VarType {
    /// Whether values of this type are integers (Integer or Enumeration).
    pub fn is_integral(self) -> bool {
        !matches!(self, Self::Real)
    }
}

/// An enumeration type: named items with integer values (FMI TypeDefinitions).
#[derive(Debug, PartialEq, Eq)]
pub struct EnumType {
    /// Type name, e.g. `RlsMode`.
    pub name: &'static str,
    /// The items.
    pub items: &'static [EnumItem],
}

/// One item of an [`EnumType`].
#[derive(Debug, PartialEq, Eq)]
pub struct EnumItem {
    /// Item name as importers show it, e.g. `robust`.
    pub name: &'static str,
    /// Its value.
    pub value: i32,
    /// One line on what it means.
    pub description: &'static str,
}

impl EnumType {
    /// The item of value `value`, if any.
    pub fn item(&self, value: i64) -> Option<&EnumItem> {
        self.items.iter().find(|i| i64::from(i.value) == value)
    }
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
    /// The independent variable (time in s), served by the FMI layer from the instance's
    /// communication point; FMI 3.0 requires exactly one.
    Independent,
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
    /// Smallest legal value, inclusive (FMI `min`), if any: the layer rejects smaller values.
    pub min: Option<f64>,
    /// Largest legal value, inclusive (FMI `max`), if any: the layer rejects larger values.
    pub max: Option<f64>,
    /// For an output: the names of the knowns it depends on directly at a communication
    /// point, inputs (direct feedthrough) and parameters. FMI 3.0 lists both
    /// (`ModelStructure/Output`, `fmi3GetVariableDependencies`); FMI 2.0 counts only inputs
    /// among the knowns, so its `Outputs` list the inputs alone.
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

impl ModelError {
    /// An error with this message.
    pub fn new(message: impl Into<String>) -> Self {
        Self(message.into())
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
    /// Default experiment: stop time in s. At most 1000 steps of `step_size`: fmpy doubles the
    /// output interval of a default run until there are no more, fmusim never does, and the two
    /// then run the FMU's reference input at different steps.
    pub stop_time: f64,
    /// Default experiment: step size in s.
    pub step_size: f64,
}

/// Facts about a model that the layer computes once from its table: the GUID / instantiation
/// token and the value-reference index.
#[derive(Debug)]
pub struct ModelStatics {
    /// GUID (FMI 2.0) and instantiation token (FMI 3.0).
    pub guid: String,
    /// Table row of each value reference (`u16::MAX` where there is none).
    index: Vec<u16>,
    /// Table row of each value reference that is a Real input without a declared range
    /// (`u16::MAX` for every other): the fast path of a batch of input writes.
    real_inputs: Vec<u16>,
    /// The slot in [`CoSimModel::real_inputs_mut`] of each value reference that is a Real input
    /// without a declared range and that the model keeps in that array
    /// ([`CoSimModel::real_input_slot`]; `u16::MAX` for every other): the direct path of a
    /// batch of input writes after initialization.
    real_input_slots: Vec<u16>,
    /// The slot in [`CoSimModel::real_outputs`] of each value reference that is a Real output
    /// the model keeps in that array ([`CoSimModel::real_output_slot`]; `u16::MAX` for every
    /// other): the direct path of a batch of output reads after initialization.
    real_output_slots: Vec<u16>,
}

impl ModelStatics {
    /// Computes the statics of model `M`; panics on a table with duplicate value references
    /// (a programming error that the first test run shows).
    pub fn compute<M: CoSimModel>() -> Self {
        let vars = M::variables();
        let len = vars.iter().map(|v| v.vr as usize + 1).max().unwrap_or(0);
        let mut index = vec![u16::MAX; len];
        for (i, v) in vars.iter().enumerate() {
            assert_eq!(
                index[v.vr as usize],
                u16::MAX,
                "value reference {} is used twice",
                v.vr
            );
            index[v.vr as usize] = i as u16;
        }
        let mut real_inputs = vec![u16::MAX; len];
        for (i, v) in vars.iter().enumerate() {
            let plain = v.min.is_none() && v.max.is_none();
            if v.causality == Causality::Input && v.var_type == VarType::Real && plain {
                real_inputs[v.vr as usize] = i as u16;
            }
        }
        let mut real_input_slots = vec![u16::MAX; len];
        let slot_count = M::new().real_inputs_mut().len();
        for v in vars {
            if real_inputs[v.vr as usize] == u16::MAX {
                continue;
            }
            if let Some(slot) = M::real_input_slot(v) {
                assert!(
                    slot < slot_count && slot < usize::from(u16::MAX),
                    "real input slot {slot} of {} is beyond the {slot_count} of real_inputs_mut",
                    v.name
                );
                assert!(
                    !real_input_slots.contains(&(slot as u16)),
                    "real input slot {slot} is used twice"
                );
                real_input_slots[v.vr as usize] = slot as u16;
            }
        }
        let mut real_output_slots = vec![u16::MAX; len];
        for v in vars {
            if v.causality != Causality::Output || v.var_type != VarType::Real {
                continue;
            }
            if let Some(slot) = M::real_output_slot(v) {
                assert!(
                    slot < usize::from(u16::MAX),
                    "real output slot {slot} of {} is too large",
                    v.name
                );
                real_output_slots[v.vr as usize] = slot as u16;
            }
        }
        Self {
            guid: compute_guid::<M>(),
            index,
            real_inputs,
            real_input_slots,
            real_output_slots,
        }
    }

    /// The slot in [`CoSimModel::real_outputs`] of value reference `vr` if it is a Real output
    /// that the model keeps there.
    #[inline]
    pub fn real_output_slot(&self, vr: u32) -> Option<usize> {
        match self.real_output_slots.get(vr as usize) {
            Some(&i) if i != u16::MAX => Some(usize::from(i)),
            _ => None,
        }
    }

    /// The slot in [`CoSimModel::real_inputs_mut`] of value reference `vr` if it is a Real
    /// input without a declared range that the model keeps there.
    #[inline]
    pub fn real_input_slot(&self, vr: u32) -> Option<usize> {
        match self.real_input_slots.get(vr as usize) {
            Some(&i) if i != u16::MAX => Some(usize::from(i)),
            _ => None,
        }
    }

    /// The table row of value reference `vr` if it is a Real input without a declared range.
    #[inline]
    pub fn real_input_row(&self, vr: u32) -> Option<usize> {
        match self.real_inputs.get(vr as usize) {
            Some(&i) if i != u16::MAX => Some(i as usize),
            _ => None,
        }
    }

    /// The table row of value reference `vr`.
    #[inline]
    pub fn row(&self, vr: u32) -> Option<usize> {
        match self.index.get(vr as usize) {
            Some(&i) if i != u16::MAX => Some(i as usize),
            _ => None,
        }
    }
}

/// A co-simulation model served by the FMI layers.
///
/// The layers do the bookkeeping common to every model and both FMI versions: value-reference
/// lookup, which variables may be set in which state, non-finite and range checks against the
/// table's `min` and `max`, enumeration items, atomic batches (a rejected call leaves the model
/// as it was), the call-order tables, FMU states and their encoding, and logging. So the setters
/// here receive only values that the table allows.
pub trait CoSimModel: Clone + Send + 'static {
    /// How a table row reaches the model's data.
    type Access: 'static;

    /// Identifier and default experiment.
    const INFO: ModelInfo;

    /// The variable table.
    fn variables() -> &'static [Variable<Self::Access>];

    /// The units the table uses.
    fn units() -> &'static [UnitDef];

    /// The statics computed once, e.g.
    /// `static S: OnceLock<ModelStatics> = OnceLock::new(); S.get_or_init(ModelStatics::compute::<Self>)`.
    fn statics() -> &'static ModelStatics;

    /// The model's own sections of its `documentation/index.html`, as HTML (equations,
    /// conventions, co-simulation semantics); the generator puts them between the generated
    /// header and the generated variable table. Empty by default.
    fn documentation_html() -> &'static str {
        ""
    }

    /// The model right after instantiation: every parameter and input at its start value.
    fn new() -> Self;

    /// Reads a Real variable. Outputs may fail before initialization if parameters are invalid.
    /// Takes `&mut self` so that a model can compute its outputs once per change of inputs or
    /// state and serve every output of a batch from that.
    fn get_real(&mut self, var: &Variable<Self::Access>) -> Result<f64, ModelError>;

    /// Writes a Real parameter or input. The layer checked that the value is finite (unless
    /// [`CoSimModel::accepts_non_finite`] says otherwise), within the row's `[min, max]` and that
    /// the variable may be set now.
    fn set_real(&mut self, var: &Variable<Self::Access>, value: f64);

    /// Whether Real input `var` takes non-finite values (NaN, infinities) as a legal value, e.g.
    /// "not measured": the layer then passes them to [`CoSimModel::set_real`] instead of
    /// rejecting them. False by default: every non-finite value is rejected, naming the
    /// variable.
    fn accepts_non_finite(var: &Variable<Self::Access>) -> bool {
        let _ = var;
        false
    }

    /// A warning that the last [`CoSimModel::do_step`] raised, taken once: the layer sends it
    /// to the logger (category `logStatusWarning`) and returns a warning status from that step.
    /// `None` by default.
    fn take_warning(&mut self) -> Option<String> {
        None
    }

    /// Where the model keeps Real input `var` in the array that
    /// [`CoSimModel::real_inputs_mut`] hands out, if it does: a batch of Real inputs after
    /// initialization is then written straight into that array (checked by the layer as for
    /// [`CoSimModel::set_real`]) instead of through `set_real`, so writing slot `i` must have
    /// the same effect as `set_real` of the variable with slot `i`. Asked once per table row
    /// (for Real inputs without a declared range only); the slots must be distinct. `None` by
    /// default: every input goes through `set_real`.
    fn real_input_slot(var: &Variable<Self::Access>) -> Option<usize> {
        let _ = var;
        None
    }

    /// The array of Real inputs that [`CoSimModel::real_input_slot`] indexes. The layer writes
    /// inputs into it after handing it out, so the model must take anything it computed from
    /// them (cached outputs) as stale. Empty by default.
    fn real_inputs_mut(&mut self) -> &mut [f64] {
        &mut []
    }

    /// Where the model keeps Real output `var` in the array that [`CoSimModel::real_outputs`]
    /// returns, if it does: a batch of Real outputs after initialization is then read straight
    /// from that array instead of through [`CoSimModel::get_real`], so slot `i` must hold what
    /// `get_real` of the variable with slot `i` returns. Asked once per Real output row. `None`
    /// by default: every output goes through `get_real`.
    fn real_output_slot(var: &Variable<Self::Access>) -> Option<usize> {
        let _ = var;
        None
    }

    /// The Real outputs at the current inputs and state, indexed by
    /// [`CoSimModel::real_output_slot`] (computed here if they are stale). A batch with a slot
    /// beyond the array is read through [`CoSimModel::get_real`] instead. Empty by default.
    fn real_outputs(&mut self) -> Result<&[f64], ModelError> {
        Ok(&[])
    }

    /// Reads an Integer or Enumeration variable.
    fn get_integer(&mut self, var: &Variable<Self::Access>) -> Result<i32, ModelError>;

    /// Writes an Integer or Enumeration parameter or input (checked by the layer: within
    /// `[min, max]`, or an item of the enumeration).
    fn set_integer(&mut self, var: &Variable<Self::Access>, value: i32);

    /// Checks the rules between parameters (e.g. a lower bound below an upper one) after tunable
    /// parameters changed between steps. `was_set(name)` tells which variables this call set, so
    /// that the error names the one the user just changed.
    fn validate_tunable(&mut self, was_set: &dyn Fn(&str) -> bool) -> Result<(), ModelError>;

    /// Checks all parameters and builds the dynamic state at the end of initialization;
    /// `was_set(name)` tells which variables were set since instantiation.
    fn exit_initialization(&mut self, was_set: &dyn Fn(&str) -> bool) -> Result<(), ModelError>;

    /// Advances the model from communication point `t` by `h` seconds (the layer checked `t` and
    /// `h`). On error the model must be unchanged.
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), ModelError>;

    /// Appends the model's complete state to `out`.
    fn serialize(&self, out: &mut Vec<u8>);

    /// Rebuilds a model from bytes written by [`CoSimModel::serialize`] of the same format. It
    /// checks the bytes, not the parameter rules: any state the model handed out comes back.
    fn deserialize(bytes: &[u8]) -> Result<Self, ModelError>;

    /// The row of value reference `vr` if it has type `var_type` (an Enumeration matches any
    /// enumeration type; the layers check integral kinds).
    fn variable(vr: u32, var_type: VarType) -> Option<&'static Variable<Self::Access>> {
        let var = &Self::variables()[Self::statics().row(vr)?];
        let same = match (var.var_type, var_type) {
            (VarType::Enumeration(_), VarType::Enumeration(_)) => true,
            (a, b) => a == b,
        };
        same.then_some(var)
    }

    /// Looks up a variable by name.
    fn variable_by_name(name: &str) -> Option<&'static Variable<Self::Access>> {
        Self::variables().iter().find(|v| v.name == name)
    }

    /// The index of `var` in the table (0-based).
    fn row_of(var: &Variable<Self::Access>) -> usize {
        Self::statics()
            .row(var.vr)
            .expect("a table row has a value reference")
    }

    /// The start value of a parameter or input, as read from [`CoSimModel::new`].
    fn start_value(var: &Variable<Self::Access>) -> Option<f64> {
        let mut fresh = Self::new();
        match (var.causality, var.var_type) {
            (Causality::Output | Causality::Independent, _) => None,
            (_, VarType::Real) => fresh.get_real(var).ok(),
            (_, _) => fresh.get_integer(var).ok().map(f64::from),
        }
    }

    /// The knowns that output `var` depends on directly at a communication point
    /// ([`Variable::depends_on`]) in value-reference order: inputs and parameters for FMI 3.0
    /// (`fmi2 = false`), inputs only for FMI 2.0. Panics on a name that is not in the table
    /// (a programming error the XML tests show at once).
    fn output_dependencies(
        var: &Variable<Self::Access>,
        fmi2: bool,
    ) -> Vec<&'static Variable<Self::Access>> {
        let mut deps: Vec<_> = var
            .depends_on
            .iter()
            .map(|name| {
                Self::variable_by_name(name)
                    .unwrap_or_else(|| panic!("dependency {name} is not in the variable table"))
            })
            .filter(|d| !fmi2 || d.causality == Causality::Input)
            .collect();
        deps.sort_by_key(|d| d.vr);
        deps
    }

    /// The knowns that every output's initial value may depend on in Initialization Mode
    /// (FMI 3.0 `InitialUnknown`): every input and every parameter, in value-reference order.
    /// The models are time-invariant, so not the start time.
    fn initial_dependencies() -> Vec<&'static Variable<Self::Access>> {
        let mut deps: Vec<_> = Self::variables()
            .iter()
            .filter(|v| matches!(v.causality, Causality::Input | Causality::Parameter))
            .collect();
        deps.sort_by_key(|d| d.vr);
        deps
    }

    /// The model's GUID (FMI 2.0) and instantiation token (FMI 3.0).
    fn guid() -> &'static str {
        &Self::statics().guid
    }
}

/// A GUID that changes whenever the table, the units or the identifier change: a name-based (v5)
/// UUID of their canonical text.
fn compute_guid<M: CoSimModel>() -> String {
    let mut text = format!(
        "{} {} {:?}\n",
        M::INFO.model_identifier,
        env!("CARGO_PKG_VERSION"),
        M::units()
    );
    for v in M::variables() {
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
            M::start_value(v),
            v.depends_on,
            v.description
        ));
    }
    uuid::Uuid::new_v5(&uuid::Uuid::NAMESPACE_OID, text.as_bytes())
        .braced()
        .to_string()
}

/// A static that holds a model's [`ModelStatics`]; `CoSimModel::statics` returns
/// `STATICS.get_or_init(ModelStatics::compute::<Self>)`.
pub type StaticsCell = OnceLock<ModelStatics>;
