//! Getting and setting variables in batches, the same for both FMI versions: value-reference
//! lookup, the checks of the variable table (causality and variability against the life-cycle
//! state, finiteness, the inclusive `[min, max]`, enumeration items), and commit-on-success: a
//! rejected call changes nothing.

use crate::instance::{Instance, State, Version};
use crate::model::{Causality, CoSimModel, ModelError, VarType, Variability, Variable};

/// The variable types one getter or setter serves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Serves {
    Real,
    Integer,
    Enumeration,
    Integral,
}

/// Which variables a getter or setter of a version serves, and its name for messages.
#[derive(Debug, Clone, Copy)]
pub struct Access {
    /// The type name in messages, e.g. "Real" or "Int64".
    pub label: &'static str,
    serves: Serves,
}

impl Access {
    /// Real (FMI 2.0) and Float64 (FMI 3.0) variables.
    pub const fn real(label: &'static str) -> Self {
        Self {
            label,
            serves: Serves::Real,
        }
    }
    /// Integer variables only (FMI 3.0 Int32).
    pub const fn integer(label: &'static str) -> Self {
        Self {
            label,
            serves: Serves::Integer,
        }
    }
    /// Enumeration variables only (FMI 3.0 Int64).
    pub const fn enumeration(label: &'static str) -> Self {
        Self {
            label,
            serves: Serves::Enumeration,
        }
    }
    /// Integer and Enumeration variables (FMI 2.0 Integer).
    pub const fn integral(label: &'static str) -> Self {
        Self {
            label,
            serves: Serves::Integral,
        }
    }

    /// Whether a variable of type `t` is served.
    #[inline]
    pub fn accepts(self, t: VarType) -> bool {
        match self.serves {
            Serves::Real => matches!(t, VarType::Real),
            Serves::Integer => matches!(t, VarType::Integer),
            Serves::Enumeration => matches!(t, VarType::Enumeration(_)),
            Serves::Integral => t.is_integral(),
        }
    }
}

/// The table row of value reference `vr` if `access` serves its type.
#[inline(always)]
fn lookup_row<M: CoSimModel>(vr: u32, access: Access) -> Result<usize, ModelError> {
    M::statics()
        .row(vr)
        .filter(|&i| access.accepts(M::variables()[i].var_type))
        .ok_or_else(|| unknown_value_reference(vr, access))
}

/// The error of [`lookup_row`], out of line so that the lookup itself inlines.
#[cold]
#[inline(never)]
fn unknown_value_reference(vr: u32, access: Access) -> ModelError {
    ModelError(format!(
        "unknown value reference {vr} for type {}",
        access.label
    ))
}

#[inline(always)]
fn lookup<M: CoSimModel>(
    vr: u32,
    access: Access,
) -> Result<&'static Variable<M::Access>, ModelError> {
    lookup_row::<M>(vr, access).map(|i| &M::variables()[i])
}

/// Whether `var` has a value in `state`. Before initialization (FMI 3.0's Instantiated, where
/// getters return start values) only variables with a start value have one: inputs and
/// parameters. Outputs are calculated (no start value) and time starts at
/// `EnterInitializationMode`.
fn check_gettable<A>(var: &Variable<A>, state: State) -> Result<(), ModelError> {
    if state != State::Instantiated {
        return Ok(());
    }
    match var.causality {
        Causality::Output => Err(ModelError(format!(
            "{} is a calculated output without a start value: it has a value from \
             Initialization Mode on",
            var.name
        ))),
        Causality::Independent => Err(ModelError(format!(
            "{} is the independent variable: it has a value from Initialization Mode on",
            var.name
        ))),
        Causality::Parameter | Causality::Input => Ok(()),
    }
}

/// Reads Real variables into `out` (same length as `vrs`).
pub fn get_reals<M: CoSimModel, V: Version>(
    inst: &mut Instance<M, V>,
    vrs: &[u32],
    out: &mut [f64],
    access: Access,
) -> Result<(), ModelError> {
    // After initialization a batch that starts with an output the model keeps in its output
    // array is read straight from that array. At the first value reference that is not such an
    // output the whole batch goes through the table instead (which gives the message of an
    // unknown one), with the outputs already computed.
    if inst.current.state.initialized() {
        let statics = M::statics();
        if vrs
            .first()
            .is_some_and(|&vr| statics.real_output_slot(vr).is_some())
        {
            let outputs = inst.current.model.real_outputs()?;
            let direct = vrs.iter().zip(out.iter_mut()).all(|(&vr, value)| {
                match statics.real_output_slot(vr).and_then(|s| outputs.get(s)) {
                    Some(&v) => {
                        *value = v;
                        true
                    }
                    None => false,
                }
            });
            if direct {
                return Ok(());
            }
        }
    }
    for (&vr, slot) in vrs.iter().zip(out) {
        let var = lookup::<M>(vr, access)?;
        check_gettable(var, inst.current.state)?;
        *slot = if var.causality == Causality::Independent {
            inst.current.time
        } else {
            inst.current.model.get_real(var)?
        };
    }
    Ok(())
}

/// Reads Integer or Enumeration variables into `out` (same length as `vrs`).
pub fn get_integers<M: CoSimModel, V: Version, T: From<i32>>(
    inst: &mut Instance<M, V>,
    vrs: &[u32],
    out: &mut [T],
    access: Access,
) -> Result<(), ModelError> {
    for (&vr, slot) in vrs.iter().zip(out) {
        let var = lookup::<M>(vr, access)?;
        check_gettable(var, inst.current.state)?;
        *slot = T::from(inst.current.model.get_integer(var)?);
    }
    Ok(())
}

/// Whether `var` may be set in `state`: before the end of initialization parameters and
/// inputs; afterwards inputs and tunable parameters only; outputs never.
fn check_settable<A>(var: &Variable<A>, state: State) -> Result<(), ModelError> {
    match (var.causality, var.variability) {
        (Causality::Output, _) => Err(ModelError(format!(
            "{} is an output and cannot be set",
            var.name
        ))),
        (Causality::Independent, _) => Err(ModelError(format!(
            "{} is the independent variable and cannot be set",
            var.name
        ))),
        (Causality::Parameter, Variability::Fixed) if state.initialized() => {
            Err(ModelError(format!(
                "{} is a fixed parameter and cannot be set after initialization",
                var.name
            )))
        }
        _ => Ok(()),
    }
}

/// Checks a value against the row's inclusive `[min, max]` (the common case, in range, inline;
/// the message out of line).
#[inline]
fn check_range<A>(
    var: &Variable<A>,
    value: f64,
    shown: &dyn std::fmt::Display,
) -> Result<(), ModelError> {
    let below = var.min.is_some_and(|min| value < min);
    let above = var.max.is_some_and(|max| value > max);
    if below || above {
        return Err(out_of_range(var, shown));
    }
    Ok(())
}

#[cold]
#[inline(never)]
fn out_of_range<A>(var: &Variable<A>, shown: &dyn std::fmt::Display) -> ModelError {
    let fmt = |b: Option<f64>| b.map_or_else(|| "-".to_string(), |b| format!("{b:e}"));
    ModelError(format!(
        "invalid parameter {} = {shown}: must be in [{}, {}]",
        var.name,
        fmt(var.min),
        fmt(var.max)
    ))
}

/// Checks a Real value for `var`: finite and within the row's range.
#[inline]
pub fn check_real<A>(var: &Variable<A>, value: f64) -> Result<(), ModelError> {
    if !value.is_finite() {
        return Err(ModelError(format!(
            "{} = {value} rejected: the value must be finite",
            var.name
        )));
    }
    check_range(var, value, &value)
}

/// Checks an integral value for `var`: an item of its enumeration, or within its range.
pub fn check_integer<A>(var: &Variable<A>, value: i64) -> Result<i32, ModelError> {
    if let VarType::Enumeration(e) = var.var_type {
        return match e.item(value) {
            Some(item) => Ok(item.value),
            None => {
                let items = e
                    .items
                    .iter()
                    .map(|i| format!("{} ({})", i.value, i.name))
                    .collect::<Vec<_>>()
                    .join(", ");
                Err(ModelError(format!(
                    "invalid parameter {} = {value}: must be one of {items}",
                    var.name
                )))
            }
        };
    }
    check_range(var, value as f64, &value)?;
    i32::try_from(value)
        .map_err(|_| ModelError(format!("{} = {value} is out of the Int32 range", var.name)))
}

/// The largest batch [`set_reals`] writes without [`set_batch`]'s per-value checks: that of a
/// communication point, a few inputs (their entries are kept on the stack, zeroed per call).
const PLAIN_MAX: usize = 16;

/// Looks up each value reference of a batch with `lookup` (a row or a slot of
/// [`crate::ModelStatics`], both below `u16::MAX`) into `found`: whether every one has an entry
/// and every value is finite.
#[inline(always)]
fn find_all(
    vrs: &[u32],
    values: &[f64],
    found: &mut [u16; PLAIN_MAX],
    lookup: impl Fn(u32) -> Option<usize>,
) -> bool {
    vrs.iter()
        .zip(values)
        .zip(found.iter_mut())
        .all(|((&vr, v), entry)| match lookup(vr) {
            Some(i) if v.is_finite() => {
                *entry = i as u16;
                true
            }
            _ => false,
        })
}

/// Sets a batch of Real values (FMI 2.0 Real, FMI 3.0 Float64). A batch of finite values for
/// Real inputs without a declared range, the batch of every communication point, is written at
/// once (an input may be set in every state a setter is allowed in, so nothing else is to be
/// checked): after initialization straight into the model's input array if the model keeps
/// every one of them there ([`CoSimModel::real_input_slot`]), otherwise through
/// [`CoSimModel::set_real`]. Any other batch goes through [`set_batch`], which checks each value
/// against the table and names the one it rejects.
#[inline]
pub fn set_reals<M: CoSimModel, V: Version>(
    inst: &mut Instance<M, V>,
    vrs: &[u32],
    values: &[f64],
    access: Access,
) -> Result<(), ModelError> {
    if vrs.len() <= PLAIN_MAX {
        let statics = M::statics();
        let mut slots = [0u16; PLAIN_MAX];
        // After initialization nothing is recorded per row: a batch of finite values for inputs
        // the model keeps in its input array goes straight into that array, all checked before
        // the first is written.
        if inst.current.state.initialized()
            && find_all(vrs, values, &mut slots, |vr| statics.real_input_slot(vr))
        {
            let inputs = inst.current.model.real_inputs_mut();
            for (&slot, &value) in slots.iter().zip(values) {
                // ModelStatics checked every slot against the array's length.
                inputs[usize::from(slot)] = value;
            }
            return Ok(());
        }
        // The rows of the batch, looked up once: for the check here and for the writes.
        let mut rows = [0u16; PLAIN_MAX];
        if find_all(vrs, values, &mut rows, |vr| statics.real_input_row(vr)) {
            let vars = M::variables();
            let initialized = inst.current.state.initialized();
            for (&row, &value) in rows.iter().zip(values) {
                let row = usize::from(row);
                inst.current.model.set_real(&vars[row], value);
                if !initialized {
                    inst.set_since_instantiation[row] = true;
                }
            }
            return Ok(());
        }
    }
    set_batch(
        inst,
        vrs,
        values,
        access,
        |var, value| {
            if !value.is_finite() && M::accepts_non_finite(var) {
                return Ok(());
            }
            check_real(var, value)
        },
        M::set_real,
    )
}

/// Sets a batch: every value is checked first (nothing is written if one fails); inputs are then
/// written in place, and a batch that changes parameters after initialization is applied to a
/// copy of the model that is committed only if [`CoSimModel::validate_tunable`] accepts it.
pub fn set_batch<M: CoSimModel, V: Version, T: Copy>(
    inst: &mut Instance<M, V>,
    vrs: &[u32],
    values: &[T],
    access: Access,
    check: impl Fn(&Variable<M::Access>, T) -> Result<(), ModelError>,
    mut write: impl FnMut(&mut M, &Variable<M::Access>, T),
) -> Result<(), ModelError> {
    let state = inst.current.state;
    let vars = M::variables();
    // Each value reference is looked up once; the rows are kept for the writes (on the stack
    // for the usual batch of a few values).
    let mut few = [0u16; 16];
    let mut many = Vec::new();
    let rows: &mut [u16] = if vrs.len() <= few.len() {
        &mut few[..vrs.len()]
    } else {
        many.resize(vrs.len(), 0);
        &mut many
    };
    let mut parameter_changed = false;
    for ((&vr, &value), row) in vrs.iter().zip(values).zip(rows.iter_mut()) {
        let i = lookup_row::<M>(vr, access)?;
        let var = &vars[i];
        check_settable(var, state)?;
        check(var, value)?;
        parameter_changed |= var.causality == Causality::Parameter;
        // The table has fewer than u16::MAX rows (ModelStatics indexes them with u16).
        *row = i as u16;
    }
    let rows = &*rows;
    if parameter_changed && state.initialized() {
        let mut model = inst.current.model.clone();
        for (&row, &value) in rows.iter().zip(values) {
            write(&mut model, &vars[usize::from(row)], value);
        }
        model.validate_tunable(&|name| {
            rows.iter().any(|&row| vars[usize::from(row)].name == name)
        })?;
        inst.current.model = model;
    } else {
        for (&row, &value) in rows.iter().zip(values) {
            write(&mut inst.current.model, &vars[usize::from(row)], value);
        }
        if !state.initialized() {
            // Before initialization: remembered for the checks at its end.
            for &row in rows {
                inst.set_since_instantiation[usize::from(row)] = true;
            }
        }
    }
    Ok(())
}

/// Exits initialization mode: the model checks every parameter (naming, for a rule between two
/// parameters, the one the user set) and builds its dynamic state; on error nothing changes.
pub fn exit_initialization<M: CoSimModel, V: Version>(
    inst: &mut Instance<M, V>,
) -> Result<(), ModelError> {
    let mut model = inst.current.model.clone();
    let vars = M::variables();
    let set = &inst.set_since_instantiation;
    model.exit_initialization(&|name| {
        vars.iter()
            .position(|v| v.name == name)
            .is_some_and(|i| set[i])
    })?;
    inst.current.model = model;
    inst.current.time = inst.current.start_time;
    inst.current.state = State::StepMode;
    Ok(())
}
