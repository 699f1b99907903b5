//! What both plant FMUs (crates `cart-pole-fmu` and `cart-pole-rapier-fmu`) share: the inputs,
//! the outputs, the physical parameters and the initial state, their table rows
//! ([`plant_variables!`]), units, limits ([`limits`]), access and encoding. A plant FMU adds its
//! own settings `S` to [`PlantParams`]. This crate exports no FMI function, so both FMU crates
//! can link it.
//!
//! Semantics common to both: the inputs `u` (N, force on the cart along +x) and `d` (rad/s^2,
//! entering `x2'`) set at a communication point t are held over [t, t+h]; the outputs at a
//! communication point are the plant's state at that time, before any input of that point acts
//! (no direct feedthrough). `x2_dot` is defined by each plant (see its model). The output
//! `u_applied` (N) is the force that acted on the cart over the last completed step: exactly the
//! `u` held over it, 0 before the first step. It is part of the state, not of the inputs: setting
//! `u` between steps does not change it, so connecting it to a controller's input makes no
//! algebraic loop.

#![warn(missing_docs)]

pub mod limits;

use crate::limits::Limit;
use fmi_export::codec::{Reader, Writer};
use fmi_export::{ModelError, UnitDef};
use prnn_abc::model::{CartPoleState, ModelParams};
use prnn_abc::plant::Plant;

/// The inputs of a plant FMU, held over each step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantInputs {
    /// Horizontal force on the cart along +x in N.
    pub u: f64,
    /// Disturbance entering `x2'` directly, in rad/s^2.
    pub d: f64,
}

/// The outputs of a plant FMU at a communication point.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Readings {
    /// Pole angle from upright in rad, counter-clockwise positive.
    pub x1: f64,
    /// Pole angular velocity in rad/s.
    pub x2: f64,
    /// Pole angular acceleration in rad/s^2, as the plant defines it.
    pub x2_dot: f64,
    /// Cart position along +x in m.
    pub x: f64,
    /// Cart velocity along +x in m/s.
    pub v: f64,
    /// Force in N applied to the cart over the last completed step (the input `u` held over
    /// it); 0 before the first step.
    pub u_applied: f64,
}

impl Readings {
    /// The readings of `plant` after its last step, which ran under the force `u_applied` in N
    /// (0 before the first step).
    pub fn of(plant: &impl Plant, u_applied: f64) -> Self {
        Self {
            x1: plant.x1(),
            x2: plant.x2(),
            x2_dot: plant.x2_dot(),
            x: plant.cart_position(),
            v: plant.cart_velocity(),
            u_applied,
        }
    }

    /// Whether every reading is finite.
    pub fn is_finite(&self) -> bool {
        [
            self.x1,
            self.x2,
            self.x2_dot,
            self.x,
            self.v,
            self.u_applied,
        ]
        .iter()
        .all(|v| v.is_finite())
    }
}

/// The parameters of a plant FMU: the physical ones, the initial state and the plant's own
/// settings `S`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantParams<S> {
    /// `g` (m/s^2), `m_c` (kg), `m` (kg), `l` (m) of the plant.
    pub model: ModelParams,
    /// The initial state: `x1_0` (rad), `x2_0` (rad/s), `x_0` (m), `v_0` (m/s).
    pub initial: CartPoleState,
    /// The plant's own settings.
    pub settings: S,
}

impl<S: Default> Default for PlantParams<S> {
    fn default() -> Self {
        Self {
            model: ModelParams::default(),
            initial: CartPoleState::default(),
            settings: S::default(),
        }
    }
}

/// Checks `value` against `limit`, as a model error naming the parameter.
pub fn check(limit: Limit, value: f64) -> Result<(), ModelError> {
    limit.check(value).map_err(|e| ModelError(e.to_string()))
}

impl<S> PlantParams<S> {
    /// Checks the physical parameters and the initial state against their limits.
    pub fn validate_common(&self) -> Result<(), ModelError> {
        let (p, x) = (&self.model, &self.initial);
        for (limit, value) in [
            (limits::G, p.g),
            (limits::M_C, p.m_c),
            (limits::M, p.m),
            (limits::L, p.l),
            (limits::X1_0, x.x1),
            (limits::X2_0, x.x2),
            (limits::X_0, x.xc),
            (limits::V_0, x.vc),
        ] {
            check(limit, value)?;
        }
        Ok(())
    }
}

/// How a table row of a plant FMU reaches the model's data.
#[derive(Debug)]
pub enum Access<S: 'static> {
    /// A Real input.
    Input(fn(&mut PlantInputs) -> &mut f64),
    /// A Real parameter.
    Param(fn(&mut PlantParams<S>) -> &mut f64),
    /// An Integer or Enumeration parameter.
    IntParam(fn(&mut PlantParams<S>) -> &mut i32),
    /// A Real output.
    Output(fn(&Readings) -> f64),
    /// The independent variable `time`, which the FMI layer serves from the instance's time.
    Time,
}

impl<S> Clone for Access<S> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<S> Copy for Access<S> {}

impl<S: Copy> Access<S> {
    /// Reads a Real row; `readings` computes the outputs when one is asked for.
    pub fn get_real(
        self,
        name: &str,
        inputs: &PlantInputs,
        params: &PlantParams<S>,
        readings: impl FnOnce() -> Readings,
    ) -> Result<f64, ModelError> {
        match self {
            Self::Input(f) => Ok(*f(&mut inputs.clone())),
            Self::Param(f) => Ok(*f(&mut params.clone())),
            Self::Output(f) => Ok(f(&readings())),
            Self::IntParam(_) => Err(ModelError(format!("{name} is not a Real"))),
            Self::Time => Err(ModelError(format!(
                "{name} is the independent variable, served by the FMI layer"
            ))),
        }
    }

    /// Writes a Real row (the layer checked the value).
    pub fn set_real(self, inputs: &mut PlantInputs, params: &mut PlantParams<S>, value: f64) {
        match self {
            Self::Input(f) => *f(inputs) = value,
            Self::Param(f) => *f(params) = value,
            Self::Output(_) | Self::IntParam(_) | Self::Time => {}
        }
    }

    /// Reads an Integer or Enumeration row.
    pub fn get_integer(self, name: &str, params: &PlantParams<S>) -> Result<i32, ModelError> {
        match self {
            Self::IntParam(f) => Ok(*f(&mut params.clone())),
            _ => Err(ModelError(format!("{name} is not an Integer"))),
        }
    }

    /// Writes an Integer or Enumeration row (the layer checked the value).
    pub fn set_integer(self, params: &mut PlantParams<S>, value: i32) {
        if let Self::IntParam(f) = self {
            *f(params) = value;
        }
    }
}

/// The variable table of a plant FMU: the rows both plants share (inputs `u`, `d`; outputs `x1`,
/// `x2`, `x2_dot`, `x`, `v`, `u_applied`; parameters `g`, `m_c`, `m`, `l`, `x1_0`, `x2_0`, `x_0`, `v_0`, all
/// fixed after initialization, ranges from [`crate::limits`]) followed by the plant's own rows.
/// `$x2_dot` is the description of `x2_dot`, which each plant defines.
#[macro_export]
macro_rules! plant_variables {
    ($x2_dot:literal; $($extra:expr),* $(,)?) => {{
        use $crate::limits as lim;
        use $crate::{hi, lo, row, Access};
        use fmi_export::{Causality::*, VarType, Variability::*};
        const R: VarType = VarType::Real;
        const N: Option<f64> = None;
        [
            row("u", 0, R, Input, Continuous, Some("N"), N, N, Access::Input(|i| &mut i.u),
                "Horizontal force on the cart along +x, held over [t, t+h]"),
            row("d", 1, R, Input, Continuous, Some("rad/s2"), N, N, Access::Input(|i| &mut i.d),
                "Disturbance entering x2' directly (a torque on the pole), held over [t, t+h]"),
            row("x1", 10, R, Output, Continuous, Some("rad"), N, N, Access::Output(|o| o.x1),
                "Pole angle from upright, counter-clockwise positive (positive leans the top towards -x)"),
            row("x2", 11, R, Output, Continuous, Some("rad/s"), N, N, Access::Output(|o| o.x2),
                "Pole angular velocity x1'"),
            row("x2_dot", 12, R, Output, Continuous, Some("rad/s2"), N, N, Access::Output(|o| o.x2_dot),
                $x2_dot),
            row("x", 13, R, Output, Continuous, Some("m"), N, N, Access::Output(|o| o.x),
                "Cart position along +x"),
            row("v", 14, R, Output, Continuous, Some("m/s"), N, N, Access::Output(|o| o.v),
                "Cart velocity along +x"),
            row("u_applied", 15, R, Output, Continuous, Some("N"), N, N, Access::Output(|o| o.u_applied),
                "Force applied to the cart over the last completed step (the input u held over it); 0 before the first step. A state: it does not depend directly on any input, so connecting it to the controller's u_applied makes no algebraic loop"),
            row("g", 20, R, Parameter, Fixed, Some("m/s2"), lo(lim::G), hi(lim::G), Access::Param(|p| &mut p.model.g),
                "Gravitational acceleration"),
            row("m_c", 21, R, Parameter, Fixed, Some("kg"), lo(lim::M_C), hi(lim::M_C), Access::Param(|p| &mut p.model.m_c),
                "Cart mass"),
            row("m", 22, R, Parameter, Fixed, Some("kg"), lo(lim::M), hi(lim::M), Access::Param(|p| &mut p.model.m),
                "Pole mass (a uniform rod of length 2 l)"),
            row("l", 23, R, Parameter, Fixed, Some("m"), lo(lim::L), hi(lim::L), Access::Param(|p| &mut p.model.l),
                "Pivot to pole centre of mass distance (half the rod length)"),
            row("x1_0", 24, R, Parameter, Fixed, Some("rad"), lo(lim::X1_0), hi(lim::X1_0), Access::Param(|p| &mut p.initial.x1),
                "Initial pole angle"),
            row("x2_0", 25, R, Parameter, Fixed, Some("rad/s"), lo(lim::X2_0), hi(lim::X2_0), Access::Param(|p| &mut p.initial.x2),
                "Initial pole angular velocity"),
            row("x_0", 26, R, Parameter, Fixed, Some("m"), lo(lim::X_0), hi(lim::X_0), Access::Param(|p| &mut p.initial.xc),
                "Initial cart position"),
            row("v_0", 27, R, Parameter, Fixed, Some("m/s"), lo(lim::V_0), hi(lim::V_0), Access::Param(|p| &mut p.initial.vc),
                "Initial cart velocity"),
            row("time", 9, R, Independent, Continuous, Some("s"), N, N, Access::Time,
                "Simulation time: the communication point the FMU has reached"),
            $($extra),*
        ]
    }};
}

/// The `CoSimModel` items that both plant FMUs share, for the body of their `impl CoSimModel`:
/// the tables (the invoking module's `VARIABLES`, `UNITS` and `STATICS`), a new instance with
/// `<$params>::default()`, no inputs, no force applied yet (`u_applied = 0`) and no plant yet, and
/// the get and set of reals and integers through [`Access`]. Every parameter of a plant is fixed,
/// so `validate_tunable` has nothing to check. The model struct has the fields `params`,
/// `inputs`, `u_applied` (f64, N) and `plant` (an `Option`) and a method `readings()`.
#[macro_export]
macro_rules! plant_model_common {
    ($params:ty) => {
        fn variables() -> &'static [fmi_export::Variable<Self::Access>] {
            &VARIABLES
        }

        fn units() -> &'static [fmi_export::UnitDef] {
            &UNITS
        }

        fn statics() -> &'static fmi_export::ModelStatics {
            STATICS.get_or_init(fmi_export::ModelStatics::compute::<Self>)
        }

        fn new() -> Self {
            Self {
                params: <$params>::default(),
                inputs: $crate::PlantInputs::default(),
                u_applied: 0.0,
                plant: None,
            }
        }

        fn get_real(
            &mut self,
            var: &fmi_export::Variable<Self::Access>,
        ) -> Result<f64, fmi_export::ModelError> {
            var.access
                .get_real(var.name, &self.inputs, &self.params, || self.readings())
        }

        fn set_real(&mut self, var: &fmi_export::Variable<Self::Access>, value: f64) {
            var.access
                .set_real(&mut self.inputs, &mut self.params, value);
        }

        fn get_integer(
            &mut self,
            var: &fmi_export::Variable<Self::Access>,
        ) -> Result<i32, fmi_export::ModelError> {
            var.access.get_integer(var.name, &self.params)
        }

        fn set_integer(&mut self, var: &fmi_export::Variable<Self::Access>, value: i32) {
            var.access.set_integer(&mut self.params, value);
        }

        fn validate_tunable(
            &mut self,
            _was_set: &dyn Fn(&str) -> bool,
        ) -> Result<(), fmi_export::ModelError> {
            // Every parameter is fixed: the layer refuses them after initialization.
            Ok(())
        }
    };
}

/// One table row without direct-feedthrough dependencies (no output of a plant depends directly
/// on an input).
#[allow(clippy::too_many_arguments)]
pub const fn row<A>(
    name: &'static str,
    vr: u32,
    var_type: fmi_export::VarType,
    causality: fmi_export::Causality,
    variability: fmi_export::Variability,
    unit: Option<&'static str>,
    min: Option<f64>,
    max: Option<f64>,
    access: A,
    description: &'static str,
) -> fmi_export::Variable<A> {
    fmi_export::Variable {
        name,
        vr,
        var_type,
        causality,
        variability,
        description,
        unit,
        min,
        max,
        depends_on: &[],
        access,
    }
}

/// A limit's lower bound as a table row's `min`.
pub const fn lo(l: Limit) -> Option<f64> {
    Some(l.min)
}

/// A limit's upper bound as a table row's `max`.
pub const fn hi(l: Limit) -> Option<f64> {
    Some(l.max)
}

/// A unit with exponents of `(kg, m, s, rad)`.
pub const fn unit(name: &'static str, kg: i32, m: i32, s: i32, rad: i32) -> UnitDef {
    UnitDef {
        name,
        kg,
        m,
        s,
        rad,
    }
}

/// The units of the shared rows.
pub const COMMON_UNITS: [UnitDef; 9] = [
    unit("s", 0, 0, 1, 0),
    unit("rad", 0, 0, 0, 1),
    unit("rad/s", 0, 0, -1, 1),
    unit("rad/s2", 0, 0, -2, 1),
    unit("N", 1, 1, -2, 0),
    unit("m", 0, 1, 0, 0),
    unit("m/s", 0, 1, -1, 0),
    unit("m/s2", 0, 1, -2, 0),
    unit("kg", 1, 0, 0, 0),
];

/// Rejects a non-finite number read from a serialized state.
pub fn finite(v: f64, what: &str) -> Result<f64, ModelError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ModelError(format!(
            "serialized state is corrupt: non-finite {what}"
        )))
    }
}

/// Writes every parameter of `table` (in table order) and the inputs.
pub fn write_params_and_inputs<S: Copy>(
    w: &mut Writer<'_>,
    table: &[fmi_export::Variable<Access<S>>],
    params: &PlantParams<S>,
    inputs: &PlantInputs,
) {
    let mut p = *params;
    for var in table {
        match var.access {
            Access::Param(f) => w.f64(*f(&mut p)),
            Access::IntParam(f) => w.i32(*f(&mut p)),
            _ => {}
        }
    }
    w.f64(inputs.u);
    w.f64(inputs.d);
}

/// Reads what [`write_params_and_inputs`] wrote into `params` (which holds the defaults of
/// fields the table does not reach) and returns the inputs. Integers must lie within their
/// rows' `[min, max]` or be items of their enumerations; parameter rules are not checked.
pub fn read_params_and_inputs<S: Copy>(
    r: &mut Reader<'_>,
    table: &[fmi_export::Variable<Access<S>>],
    params: &mut PlantParams<S>,
) -> Result<PlantInputs, ModelError> {
    for var in table {
        match var.access {
            Access::Param(f) => *f(params) = finite(r.f64()?, var.name)?,
            Access::IntParam(f) => {
                let v = r.i32()?;
                let ok = match var.var_type {
                    fmi_export::VarType::Enumeration(e) => e.item(v.into()).is_some(),
                    _ => {
                        var.min.is_none_or(|m| f64::from(v) >= m)
                            && var.max.is_none_or(|m| f64::from(v) <= m)
                    }
                };
                if !ok {
                    return Err(ModelError(format!(
                        "serialized state is corrupt: {} = {v}",
                        var.name
                    )));
                }
                *f(params) = v;
            }
            _ => {}
        }
    }
    Ok(PlantInputs {
        u: finite(r.f64()?, "input u")?,
        d: finite(r.f64()?, "input d")?,
    })
}

/// The error of a step whose end state is not finite; the model is left as it was.
pub fn non_finite_step(t: f64, h: f64, inputs: &PlantInputs) -> ModelError {
    ModelError(format!(
        "the plant's state is not finite after the step from t = {t} by h = {h} with u = {}, d = {}: \
         the step is too long for the plant's settings or the inputs too large; nothing changed",
        inputs.u, inputs.d
    ))
}
