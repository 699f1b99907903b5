//! The PrnnAbc co-simulation model: the controller behind the variable table that the FMI layer
//! serves and that the modelDescription.xml of both FMI versions is generated from.

use fmi_export::codec::{Reader, Writer};
use fmi_export::{
    Causality, CoSimModel, EnumItem, EnumType, ModelError, ModelInfo, ModelStatics, StaticsCell,
    UnitDef, VarType, Variability, Variable,
};
use prnn_abc::backstepping::Reference;
use prnn_abc::controller::{
    AccelerationSource, Controller, ControllerParams, ForceSource, Inputs, Outputs, PhiStart,
    Sample,
};
use prnn_abc::limits::{self, Limit};
use prnn_abc::qp::Qp;
use prnn_abc::rls::{Rls, RlsMode};
use prnn_abc::ParamError;

/// How a table row reaches the model's data.
#[derive(Debug, Clone, Copy)]
pub enum Access {
    /// A Real input.
    Input(Input),
    /// A Real parameter.
    Param(fn(&mut ControllerParams) -> &mut f64),
    /// An Integer parameter holding an enumeration.
    IntParam(IntParam),
    /// A Real output, by its place in the model's output array.
    Output(Output),
    /// The independent variable `time`, which the FMI layer serves from the instance's time.
    Time,
}

/// The Real inputs, numbered by their place in the model's input array (which is also their
/// order in the serialized state). The FMI layer writes a communication point's batch straight
/// into that array ([`CoSimModel::real_input_slot`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// `x1`, the pole angle in rad.
    X1 = 0,
    /// `x2`, the pole angular velocity in rad/s.
    X2 = 1,
    /// `x2_dot`, the measured angular acceleration in rad/s^2.
    X2Dot = 2,
    /// `x1d`, the reference angle in rad.
    X1d = 3,
    /// `x1d_dot`, its first derivative in rad/s.
    X1dDot = 4,
    /// `x1d_ddot`, its second derivative in rad/s^2.
    X1dDdot = 5,
    /// `u_applied`, the measured force over the last step in N (read with `force_source =
    /// input`; not one of the controller's [`Inputs`]).
    UApplied = 6,
}

impl Input {
    /// The number of inputs.
    pub const COUNT: usize = 7;

    /// The place of this input in the model's input array.
    #[inline]
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// The Real outputs, numbered by their place in the model's output array, which the FMI layer
/// reads a batch of outputs from ([`CoSimModel::real_output_slot`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Output {
    /// `u`, the applied force in N.
    U = 0,
    /// `u_prnn`, the raw network output in N.
    UPrnn = 1,
    /// `u_qp`, the exact QP solution in N.
    UQp = 2,
    /// `phi`, the network state.
    Phi = 3,
    /// `S1`, the tracking error in rad.
    S1 = 4,
    /// `S2`, the second backstepping error in rad/s.
    S2 = 5,
    /// `V`, the Lyapunov value.
    V = 6,
    /// `theta1_hat`, the estimate of m/(m_c + m).
    Theta1 = 7,
    /// `theta2_hat`, the estimate of 1/l in 1/m.
    Theta2 = 8,
    /// `theta3_hat`, the estimate of 1/(l (m_c + m)) in 1/(kg m).
    Theta3 = 9,
    /// `d_hat`, the disturbance estimate in rad/s^2.
    DHat = 10,
}

impl Output {
    /// The number of outputs.
    pub const COUNT: usize = 11;

    /// The place of this output in the model's output array.
    #[inline]
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// The model's output array (indexed by [`Output`]) of the controller's outputs.
#[inline(always)]
fn output_array(o: &Outputs) -> [f64; Output::COUNT] {
    let mut a = [0.0; Output::COUNT];
    a[Output::U.index()] = o.u;
    a[Output::UPrnn.index()] = o.u_prnn;
    a[Output::UQp.index()] = o.u_qp;
    a[Output::Phi.index()] = o.phi;
    a[Output::S1.index()] = o.terms.s1;
    a[Output::S2.index()] = o.terms.s2;
    a[Output::V.index()] = o.terms.v;
    a[Output::Theta1.index()] = o.theta[0];
    a[Output::Theta2.index()] = o.theta[1];
    a[Output::Theta3.index()] = o.theta[2];
    a[Output::DHat.index()] = o.d_hat;
    a
}

/// The inputs of the controller from the model's input array (indexed by [`Input`]).
#[inline(always)]
fn inputs_from(a: &[f64; Input::COUNT]) -> Inputs {
    Inputs {
        x1: a[Input::X1.index()],
        x2: a[Input::X2.index()],
        x2_dot: a[Input::X2Dot.index()],
        reference: Reference {
            x1d: a[Input::X1d.index()],
            x1d_dot: a[Input::X1dDot.index()],
            x1d_ddot: a[Input::X1dDdot.index()],
        },
    }
}

/// The model's input array (indexed by [`Input`]) of the controller's inputs.
fn array_from(i: &Inputs) -> [f64; Input::COUNT] {
    let mut a = [0.0; Input::COUNT];
    a[Input::X1.index()] = i.x1;
    a[Input::X2.index()] = i.x2;
    a[Input::X2Dot.index()] = i.x2_dot;
    a[Input::X1d.index()] = i.reference.x1d;
    a[Input::X1dDot.index()] = i.reference.x1d_dot;
    a[Input::X1dDdot.index()] = i.reference.x1d_ddot;
    a
}

/// The Integer parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IntParam {
    /// `rls_mode`: 0 off, 1 paper, 2 robust, 3 disturbance, 4 disturbance only, 5 informed.
    RlsMode,
    /// `acceleration_source`: 0 finite difference, 1 the input `x2_dot`.
    AccelerationSource,
    /// `phi_start`: 0 zero, 1 warm.
    PhiStart,
    /// `force_source`: 0 command, 1 input (tunable).
    ForceSource,
}

impl IntParam {
    fn get(self, p: &ControllerParams) -> i32 {
        match self {
            Self::RlsMode => p.rls.mode as i32,
            Self::AccelerationSource => p.acceleration_source as i32,
            Self::PhiStart => p.phi_start as i32,
            Self::ForceSource => p.force_source as i32,
        }
    }

    /// Sets the parameter; false for a value that is not one of its enumeration's items.
    fn set(self, p: &mut ControllerParams, v: i32) -> bool {
        match (self, v) {
            (Self::RlsMode, _) => match RlsMode::from_code(v) {
                Some(mode) => p.rls.mode = mode,
                None => return false,
            },
            (Self::AccelerationSource, 0) => {
                p.acceleration_source = AccelerationSource::FiniteDifference
            }
            (Self::AccelerationSource, 1) => p.acceleration_source = AccelerationSource::Measured,
            (Self::PhiStart, 0) => p.phi_start = PhiStart::Zero,
            (Self::PhiStart, 1) => p.phi_start = PhiStart::Warm,
            (Self::ForceSource, _) => match ForceSource::from_code(v) {
                Some(source) => p.force_source = source,
                None => return false,
            },
            _ => return false,
        }
        true
    }
}

/// The estimator modes (`rls_mode`).
pub static RLS_MODE: EnumType = EnumType {
    name: "RlsMode",
    items: &[
        EnumItem {
            name: "off",
            value: 0,
            description: "No adaptation: the estimates stay at the model parameters",
        },
        EnumItem {
            name: "paper",
            value: 1,
            description:
                "The paper's RLS (eq. 36-40 with ERRATA 13-17): all three parameters, no projection",
        },
        EnumItem {
            name: "robust",
            value: 2,
            description: "m/(m_c+m) fixed, box projection, bounded covariance",
        },
        EnumItem {
            name: "disturbance",
            value: 3,
            description: "robust plus a random-walk estimate of the disturbance, used by the law (beyond the paper)",
        },
        EnumItem {
            name: "disturbance_only",
            value: 4,
            description: "the disturbance estimate of mode disturbance alone, the parameters held at the model (beyond the paper)",
        },
        EnumItem {
            name: "informed",
            value: 5,
            description: "the parameters from a Kalman filter with a prior at the model, a drifting disturbance and a jump test, so they move only as far as the data inform them; the law's d_hat from the disturbance-only update at those parameters (beyond the paper; the default)",
        },
    ],
};

/// Which force the estimator takes for the last step (`force_source`).
pub static FORCE_SOURCE: EnumType = EnumType {
    name: "ForceSource",
    items: &[
        EnumItem {
            name: "command",
            value: 0,
            description: "The FMU's own last force u (the default): right in every closed loop",
        },
        EnumItem {
            name: "input",
            value: 1,
            description: "The input u_applied, the force measured over the last step: for replaying logs the FMU did not produce",
        },
    ],
};

/// Where the estimator's acceleration comes from (`acceleration_source`).
pub static ACCELERATION_SOURCE: EnumType = EnumType {
    name: "AccelerationSource",
    items: &[
        EnumItem {
            name: "finite_difference",
            value: 0,
            description: "(x2(t) - x2(t-h))/h over the actual last step (ERRATA B.6)",
        },
        EnumItem {
            name: "measured",
            value: 1,
            description: "The input x2_dot",
        },
    ],
};

/// The initial network state (`phi_start`).
pub static PHI_START: EnumType = EnumType {
    name: "PhiStart",
    items: &[
        EnumItem {
            name: "zero",
            value: 0,
            description: "phi(0) = 0, as the paper implies (ERRATA B.1)",
        },
        EnumItem {
            name: "warm",
            value: 1,
            description: "phi(0) at the network's equilibrium for the initial inputs",
        },
    ],
};

// The knowns each output depends on directly at a communication point: the inputs (direct
// feedthrough; FMI 2.0 lists only these) and the parameters (FMI 3.0 counts them among the
// knowns, 2.4.8). The law evaluates `u = PR((phi - P)/Q)` with `P = T B E`, `Q = T B^2 + R`
// (eq. 23), `E` from `A-hat` (which takes `g`) and `c1`, `c2` (eq. 18), and the projection onto
// `[u_min, u_max]`. Never `x2_dot` (used by the estimator's update only), `prnn_rate` (moves
// phi over a step), or `m_c`, `m`, `l` and the estimator's settings: they set or move the
// estimates, which are the FMU's state (outputs theta*_hat, d_hat).
/// The projected force `u` and the exact QP solution `u_qp`.
const FORCE_DEPS: &[&str] = &[
    "x1", "x2", "x1d", "x1d_dot", "x1d_ddot", "c1", "c2", "T", "R", "u_min", "u_max", "g",
];
/// The raw network output `(phi - P)/Q`: no projection, so not the bounds.
const U_PRNN_DEPS: &[&str] = &[
    "x1", "x2", "x1d", "x1d_dot", "x1d_ddot", "c1", "c2", "T", "R", "g",
];
/// `S1 = x1 - x1d`.
const S1_DEPS: &[&str] = &["x1", "x1d"];
/// `S2 = x2 - x1d_dot + c1 S1` and `V = S1^2/2 + S2^2/2`.
const S2_DEPS: &[&str] = &["x1", "x2", "x1d", "x1d_dot", "c1"];

macro_rules! var {
    ($name:literal, $vr:literal, $ty:ident $(($en:expr))?, $caus:ident, $var:ident, $unit:expr, $min:expr, $max:expr, $deps:expr, $access:expr, $desc:literal) => {
        Variable {
            name: $name,
            vr: $vr,
            var_type: VarType::$ty $(($en))?,
            causality: Causality::$caus,
            variability: Variability::$var,
            description: $desc,
            unit: $unit,
            min: $min,
            max: $max,
            depends_on: $deps,
            access: $access,
        }
    };
}

const N: Option<f64> = None;

/// The declared `min` and `max` of a parameter: exactly its [`Limit`].
const fn lo(l: Limit) -> Option<f64> {
    Some(l.min)
}
const fn hi(l: Limit) -> Option<f64> {
    Some(l.max)
}

/// The variable table of PrnnAbc.
pub static VARIABLES: [Variable<Access>; 45] = [
    // Inputs, held over [t, t+h].
    var!("x1", 0, Real, Input, Continuous, Some("rad"), N, N, &[], Access::Input(Input::X1),
        "Pole angle from upright, counter-clockwise positive (positive leans the top towards -x)"),
    var!("x2", 1, Real, Input, Continuous, Some("rad/s"), N, N, &[], Access::Input(Input::X2),
        "Pole angular velocity"),
    var!("x2_dot", 2, Real, Input, Continuous, Some("rad/s2"), N, N, &[], Access::Input(Input::X2Dot),
        "Measured pole angular acceleration under the force of the last step; used only when acceleration_source = 1"),
    var!("x1d", 3, Real, Input, Continuous, Some("rad"), N, N, &[], Access::Input(Input::X1d),
        "Reference pole angle"),
    var!("x1d_dot", 4, Real, Input, Continuous, Some("rad/s"), N, N, &[], Access::Input(Input::X1dDot),
        "First derivative of the reference"),
    var!("x1d_ddot", 5, Real, Input, Continuous, Some("rad/s2"), N, N, &[], Access::Input(Input::X1dDdot),
        "Second derivative of the reference"),
    // Outputs.
    var!("u", 10, Real, Output, Continuous, Some("N"), N, N, FORCE_DEPS, Access::Output(Output::U),
        "Applied force on the cart along +x, PR((phi - P)/Q), always within [u_min, u_max]"),
    var!("u_prnn", 11, Real, Output, Continuous, Some("N"), N, N, U_PRNN_DEPS, Access::Output(Output::UPrnn),
        "Raw network output (phi - P)/Q of eq. 32, not projected"),
    var!("u_qp", 12, Real, Output, Continuous, Some("N"), N, N, FORCE_DEPS, Access::Output(Output::UQp),
        "Exact QP solution clip(-P/Q, u_min, u_max) with the current estimates"),
    var!("phi", 13, Real, Output, Continuous, None, N, N, &[], Access::Output(Output::Phi),
        "State of the projection recurrent neural network"),
    var!("S1", 14, Real, Output, Continuous, Some("rad"), N, N, S1_DEPS, Access::Output(Output::S1),
        "Tracking error S1 = x1 - x1d (eq. 4)"),
    var!("S2", 15, Real, Output, Continuous, Some("rad/s"), N, N, S2_DEPS, Access::Output(Output::S2),
        "Second backstepping error S2 = x2 - x1d_dot + c1 S1 (eq. 6)"),
    var!("V", 16, Real, Output, Continuous, None, N, N, S2_DEPS, Access::Output(Output::V),
        "Lyapunov value S1^2/2 + S2^2/2 (eq. 14)"),
    var!("theta1_hat", 17, Real, Output, Continuous, Some("1"), N, N, &[], Access::Output(Output::Theta1),
        "Estimate of m/(m_c + m)"),
    var!("theta2_hat", 18, Real, Output, Continuous, Some("1/m"), N, N, &[], Access::Output(Output::Theta2),
        "Estimate of 1/l"),
    var!("theta3_hat", 19, Real, Output, Continuous, Some("1/(kg.m)"), N, N, &[], Access::Output(Output::Theta3),
        "Estimate of 1/(l (m_c + m))"),
    // Tunable parameters.
    var!("c1", 20, Real, Parameter, Tunable, Some("1/s"), lo(limits::C1), hi(limits::C1), &[], Access::Param(|p| &mut p.c1),
        "Backstepping gain c1"),
    var!("c2", 21, Real, Parameter, Tunable, Some("1/s"), lo(limits::C2), hi(limits::C2), &[], Access::Param(|p| &mut p.c2),
        "Backstepping gain c2"),
    var!("T", 22, Real, Parameter, Tunable, Some("1"), lo(limits::T), hi(limits::T), &[], Access::Param(|p| &mut p.t),
        "Tracking weight T of the cost (eq. 19)"),
    var!("R", 23, Real, Parameter, Tunable, Some("rad2/(N2.s4)"), lo(limits::R), hi(limits::R), &[], Access::Param(|p| &mut p.r),
        "Effort weight R of the cost (eq. 19); keep R small against T B^2 (ERRATA 11)"),
    var!("prnn_rate", 24, Real, Parameter, Tunable, Some("1/s"), lo(limits::PRNN_RATE), hi(limits::PRNN_RATE), &[], Access::Param(|p| &mut p.prnn_rate),
        "Network rate lambda = 1/vartheta (ERRATA 6)"),
    var!("u_min", 25, Real, Parameter, Tunable, Some("N"), lo(limits::U_MIN), hi(limits::U_MIN), &[], Access::Param(|p| &mut p.u_min),
        "Lower force bound (< u_max)"),
    var!("u_max", 26, Real, Parameter, Tunable, Some("N"), lo(limits::U_MAX), hi(limits::U_MAX), &[], Access::Param(|p| &mut p.u_max),
        "Upper force bound (> u_min)"),
    // Fixed parameters: the model and the estimator.
    var!("g", 27, Real, Parameter, Fixed, Some("m/s2"), lo(limits::G), hi(limits::G), &[], Access::Param(|p| &mut p.model.g),
        "Gravitational acceleration of the controller's model"),
    var!("m_c", 28, Real, Parameter, Fixed, Some("kg"), lo(limits::M_C), hi(limits::M_C), &[], Access::Param(|p| &mut p.model.m_c),
        "Cart mass of the controller's model (initial estimate when adapting)"),
    var!("m", 29, Real, Parameter, Fixed, Some("kg"), lo(limits::M), hi(limits::M), &[], Access::Param(|p| &mut p.model.m),
        "Pole mass of the controller's model (initial estimate when adapting)"),
    var!("l", 30, Real, Parameter, Fixed, Some("m"), lo(limits::L), hi(limits::L), &[], Access::Param(|p| &mut p.model.l),
        "Pivot to pole centre of mass distance (half the rod length) of the controller's model"),
    var!("rls_forgetting", 31, Real, Parameter, Fixed, Some("1"), lo(limits::RLS_FORGETTING), hi(limits::RLS_FORGETTING), &[], Access::Param(|p| &mut p.rls.forgetting),
        "RLS forgetting factor; 1 keeps all data"),
    var!("rls_p0", 32, Real, Parameter, Fixed, Some("1"), lo(limits::RLS_P0), hi(limits::RLS_P0), &[], Access::Param(|p| &mut p.rls.p0),
        "Initial RLS covariance p0 (M(0) = p0 I on the adapted parameters; in rls_mode = informed the initial variance of d_hat and of the identification filter's disturbance, and the most its jump test raises that to)"),
    var!("theta2_min", 33, Real, Parameter, Fixed, Some("1/m"), lo(limits::THETA2_MIN), hi(limits::THETA2_MIN), &[], Access::Param(|p| &mut p.rls.theta2_min),
        "Robust RLS: lower bound of the estimate of 1/l"),
    var!("theta2_max", 34, Real, Parameter, Fixed, Some("1/m"), lo(limits::THETA2_MAX), hi(limits::THETA2_MAX), &[], Access::Param(|p| &mut p.rls.theta2_max),
        "Robust RLS: upper bound of the estimate of 1/l"),
    var!("theta3_min", 35, Real, Parameter, Fixed, Some("1/(kg.m)"), lo(limits::THETA3_MIN), hi(limits::THETA3_MIN), &[], Access::Param(|p| &mut p.rls.theta3_min),
        "Robust RLS: lower bound of the estimate of 1/(l (m_c + m))"),
    var!("theta3_max", 36, Real, Parameter, Fixed, Some("1/(kg.m)"), lo(limits::THETA3_MAX), hi(limits::THETA3_MAX), &[], Access::Param(|p| &mut p.rls.theta3_max),
        "Robust RLS: upper bound of the estimate of 1/(l (m_c + m))"),
    var!("rls_mode", 40, Enumeration(&RLS_MODE), Parameter, Fixed, None, N, N, &[], Access::IntParam(IntParam::RlsMode),
        "Estimator: off, paper (all three parameters), robust (m/(m_c+m) fixed, projection, bounded covariance), disturbance (robust plus a random-walk estimate d_hat of the disturbance, added to A-hat by the law; beyond the paper), disturbance_only (that estimate alone, the parameters held), informed (the parameters from a Kalman filter with a prior at the model that moves them only as far as the data inform them, d_hat as in disturbance_only)"),
    var!("acceleration_source", 41, Enumeration(&ACCELERATION_SOURCE), Parameter, Fixed, None, N, N, &[], Access::IntParam(IntParam::AccelerationSource),
        "Acceleration for the RLS: finite difference of x2 over the actual step, or the measured input x2_dot"),
    var!("phi_start", 42, Enumeration(&PHI_START), Parameter, Fixed, None, N, N, &[], Access::IntParam(IntParam::PhiStart),
        "Initial network state: zero, or warm start at the equilibrium for the initial inputs"),
    var!("rls_disturbance_drift", 43, Real, Parameter, Fixed, Some("1/s"), lo(limits::RLS_DISTURBANCE_DRIFT), hi(limits::RLS_DISTURBANCE_DRIFT), &[], Access::Param(|p| &mut p.rls.disturbance_drift),
        "Disturbance estimate d_hat (rls_mode = disturbance, disturbance_only, informed): growth rate q of the variance of d_hat per second; d_hat follows a changing disturbance with a time constant of about sqrt(h/q)"),
    var!("d_hat", 44, Real, Output, Continuous, Some("rad/s2"), N, N, &[], Access::Output(Output::DHat),
        "Estimate of the disturbance entering x2' used by the law (rls_mode = disturbance, disturbance_only, informed; 0 otherwise)"),
    // The independent variable, served by the FMI layer.
    var!("time", 45, Real, Independent, Continuous, Some("s"), N, N, &[], Access::Time,
        "Simulation time: the communication point the FMU has reached"),
    // The informed estimator's settings (appended, so the earlier value references keep theirs).
    var!("rls_noise", 46, Real, Parameter, Fixed, Some("rad/s2"), lo(limits::RLS_NOISE), hi(limits::RLS_NOISE), &[], Access::Param(|p| &mut p.rls.noise),
        "Informed estimator: standard deviation of the noise of the acceleration sample, at least (the filter takes the larger of it and its own estimate from the samples; set it to the sensor's: it weighs each sample against the prior and scales the jump test)"),
    var!("rls_prior_spread", 47, Real, Parameter, Fixed, Some("1"), lo(limits::RLS_PRIOR_SPREAD), hi(limits::RLS_PRIOR_SPREAD), &[], Access::Param(|p| &mut p.rls.prior_spread),
        "Informed estimator: relative standard deviation of the prior of 1/l and 1/(l (m_c + m)) around the model"),
    var!("rls_identification_drift", 48, Real, Parameter, Fixed, Some("rad2/s5"), lo(limits::RLS_IDENTIFICATION_DRIFT), hi(limits::RLS_IDENTIFICATION_DRIFT), &[], Access::Param(|p| &mut p.rls.identification_drift),
        "Informed estimator: growth rate of the variance of the identification filter's disturbance, in (rad/s2)^2 per second"),
    var!("rls_jump_threshold", 49, Real, Parameter, Fixed, Some("1"), lo(limits::RLS_JUMP_THRESHOLD), hi(limits::RLS_JUMP_THRESHOLD), &[], Access::Param(|p| &mut p.rls.jump_threshold),
        "Informed estimator: an innovation beyond this many predicted standard deviations is taken for a change of the disturbance"),
    // The measured force for replays (appended as well).
    var!("force_source", 50, Enumeration(&FORCE_SOURCE), Parameter, Tunable, None, N, N, &[], Access::IntParam(IntParam::ForceSource),
        "Force the estimator takes for the last step: command (the FMU's own last u, the default) or input (u_applied, for replaying a log the FMU did not produce)"),
    var!("u_applied", 51, Real, Input, Continuous, Some("N"), N, N, &[], Access::Input(Input::UApplied),
        "Force that acted on the cart over the last step, as measured (e.g. the plant's output u_applied); used by the estimator only when force_source = input. NaN or infinite: not measured, the estimator takes the command for that step and the FMU says so once through the logger"),
];

/// The units used by [`VARIABLES`].
pub static UNITS: [UnitDef; 14] = [
    UnitDef {
        name: "s",
        kg: 0,
        m: 0,
        s: 1,
        rad: 0,
    },
    UnitDef {
        name: "1",
        kg: 0,
        m: 0,
        s: 0,
        rad: 0,
    },
    UnitDef {
        name: "rad",
        kg: 0,
        m: 0,
        s: 0,
        rad: 1,
    },
    UnitDef {
        name: "rad/s",
        kg: 0,
        m: 0,
        s: -1,
        rad: 1,
    },
    UnitDef {
        name: "rad/s2",
        kg: 0,
        m: 0,
        s: -2,
        rad: 1,
    },
    UnitDef {
        name: "N",
        kg: 1,
        m: 1,
        s: -2,
        rad: 0,
    },
    UnitDef {
        name: "1/s",
        kg: 0,
        m: 0,
        s: -1,
        rad: 0,
    },
    UnitDef {
        name: "m/s2",
        kg: 0,
        m: 1,
        s: -2,
        rad: 0,
    },
    UnitDef {
        name: "kg",
        kg: 1,
        m: 0,
        s: 0,
        rad: 0,
    },
    UnitDef {
        name: "m",
        kg: 0,
        m: 1,
        s: 0,
        rad: 0,
    },
    UnitDef {
        name: "1/m",
        kg: 0,
        m: -1,
        s: 0,
        rad: 0,
    },
    UnitDef {
        name: "1/(kg.m)",
        kg: -1,
        m: -1,
        s: 0,
        rad: 0,
    },
    UnitDef {
        name: "rad2/s5",
        kg: 0,
        m: 0,
        s: -5,
        rad: 2,
    },
    UnitDef {
        name: "rad2/(N2.s4)",
        kg: -2,
        m: -2,
        s: 0,
        rad: 2,
    },
];

/// The PrnnAbc model: parameters, held inputs and, after initialization, the controller.
#[derive(Debug, Clone, PartialEq)]
pub struct PrnnAbcModel {
    /// Current parameter values (the controller's copy follows the tunable ones).
    pub params: ControllerParams,
    /// Inputs held since the last communication point, indexed by [`Input`]: the array the FMI
    /// layer writes a batch of inputs into ([`PrnnAbcModel::inputs`] reads them as the
    /// controller's [`Inputs`]).
    inputs: [f64; Input::COUNT],
    /// The controller, present from the end of initialization on.
    pub controller: Option<Controller>,
    /// The outputs for the current inputs and state (indexed by [`Output`]) and the QP they come
    /// from, computed at the first read after a change (the Reference FMUs' dirty flag): a batch
    /// of reads and the step that follows evaluate the law once.
    cache: Option<([f64; Output::COUNT], Qp)>,
    /// Set by the step in which the first measured force was not finite, and taken by the FMI
    /// layer right after it ([`CoSimModel::take_warning`]).
    force_warning: bool,
}

fn model_error(e: ParamError) -> ModelError {
    ModelError(e.to_string())
}

impl PrnnAbcModel {
    /// The inputs held since the last communication point.
    #[inline(always)]
    pub fn inputs(&self) -> Inputs {
        inputs_from(&self.inputs)
    }

    /// Holds `inputs` (as setting each input would).
    pub fn set_inputs(&mut self, inputs: &Inputs) {
        let u_applied = self.inputs[Input::UApplied.index()];
        self.inputs = array_from(inputs);
        self.inputs[Input::UApplied.index()] = u_applied;
        self.cache = None;
    }

    /// The outputs for the current inputs, indexed by [`Output`]. Before the end of
    /// initialization they are those of a freshly initialized controller, so the parameters must
    /// be valid.
    pub fn outputs(&mut self) -> Result<&[f64; Output::COUNT], ModelError> {
        if self.cache.is_none() {
            let inputs = self.inputs();
            let (outputs, qp) = match &self.controller {
                Some(c) => c.outputs_and_qp(&inputs),
                None => {
                    let mut c = Controller::new(self.params).map_err(model_error)?;
                    c.initialize(&inputs);
                    c.outputs_and_qp(&inputs)
                }
            };
            self.cache = Some((output_array(&outputs), qp));
        }
        Ok(&self.cache.as_ref().expect("just filled").0)
    }
}

/// The state format written by [`CoSimModel::serialize`]; bump on any change of layout.
const STATE_LAYOUT_VERSION: u32 = 4;

static STATICS: StaticsCell = StaticsCell::new();

impl CoSimModel for PrnnAbcModel {
    type Access = Access;

    const INFO: ModelInfo = ModelInfo {
        model_identifier: "PrnnAbc",
        description: "PRNN-ABC: projection recurrent neural network based adaptive backstepping control of an inverted pendulum on a cart",
        start_time: 0.0,
        stop_time: 1.0,
        step_size: 0.001,
    };

    #[inline]
    fn variables() -> &'static [Variable<Access>] {
        &VARIABLES
    }

    fn units() -> &'static [UnitDef] {
        &UNITS
    }

    #[inline]
    fn statics() -> &'static ModelStatics {
        STATICS.get_or_init(ModelStatics::compute::<Self>)
    }

    fn documentation_html() -> &'static str {
        include_str!("documentation.html")
    }

    fn new() -> Self {
        Self {
            params: ControllerParams::default(),
            inputs: array_from(&Inputs::default()),
            controller: None,
            cache: None,
            force_warning: false,
        }
    }

    #[inline]
    fn get_real(&mut self, var: &Variable<Access>) -> Result<f64, ModelError> {
        match var.access {
            Access::Input(i) => Ok(self.inputs[i.index()]),
            Access::Param(f) => Ok(*f(&mut self.params.clone())),
            Access::Output(o) => Ok(self.outputs()?[o.index()]),
            Access::IntParam(_) => Err(ModelError(format!("{} is not a Real", var.name))),
            Access::Time => Err(ModelError(format!(
                "{} is the independent variable, served by the FMI layer",
                var.name
            ))),
        }
    }

    #[inline]
    fn set_real(&mut self, var: &Variable<Access>, value: f64) {
        match var.access {
            Access::Input(i) => self.inputs[i.index()] = value,
            Access::Param(f) => *f(&mut self.params) = value,
            // The layer never sets outputs, time or integers through this.
            Access::Output(_) | Access::IntParam(_) | Access::Time => return,
        }
        self.cache = None;
    }

    fn accepts_non_finite(var: &Variable<Access>) -> bool {
        matches!(var.access, Access::Input(Input::UApplied))
    }

    #[inline]
    fn real_input_slot(var: &Variable<Access>) -> Option<usize> {
        match var.access {
            Access::Input(i) => Some(i.index()),
            _ => None,
        }
    }

    #[inline]
    fn real_output_slot(var: &Variable<Access>) -> Option<usize> {
        match var.access {
            Access::Output(o) => Some(o.index()),
            _ => None,
        }
    }

    #[inline]
    fn real_outputs(&mut self) -> Result<&[f64], ModelError> {
        Ok(self.outputs()?)
    }

    #[inline]
    fn real_inputs_mut(&mut self) -> &mut [f64] {
        // The layer writes inputs into it: the outputs must be computed again.
        self.cache = None;
        &mut self.inputs
    }

    fn get_integer(&mut self, var: &Variable<Access>) -> Result<i32, ModelError> {
        match var.access {
            Access::IntParam(p) => Ok(p.get(&self.params)),
            _ => Err(ModelError(format!("{} is not an Integer", var.name))),
        }
    }

    fn set_integer(&mut self, var: &Variable<Access>, value: i32) {
        if let Access::IntParam(p) = var.access {
            // The layer checked that `value` is one of the enumeration's items.
            let known = p.set(&mut self.params, value);
            debug_assert!(
                known,
                "{} = {value} passed the layer's item check",
                var.name
            );
            self.cache = None;
        }
    }

    fn validate_tunable(&mut self, was_set: &dyn Fn(&str) -> bool) -> Result<(), ModelError> {
        self.params
            .validate_tunable_blaming(was_set)
            .map_err(model_error)?;
        if let Some(c) = &mut self.controller {
            c.set_tunable(&self.params).map_err(model_error)?;
        }
        self.cache = None;
        Ok(())
    }

    fn exit_initialization(&mut self, was_set: &dyn Fn(&str) -> bool) -> Result<(), ModelError> {
        self.params.validate_blaming(was_set).map_err(model_error)?;
        let mut c = Controller::new(self.params).map_err(model_error)?;
        c.initialize(&self.inputs());
        self.controller = Some(c);
        self.cache = None;
        Ok(())
    }

    #[inline]
    fn do_step(&mut self, _t: f64, h: f64) -> Result<(), ModelError> {
        let c = self
            .controller
            .as_mut()
            .ok_or_else(|| ModelError("the model is not initialized".into()))?;
        let inputs = inputs_from(&self.inputs);
        let u_applied = self.inputs[Input::UApplied.index()];
        let substituted = c.substituted_forces;
        match &self.cache {
            // The QP the outputs at t came from: the law is evaluated once per period.
            Some((_, qp)) => c.step_with_force(&inputs, qp, h, u_applied),
            None => {
                let (_, qp) = c.qp(&inputs);
                c.step_with_force(&inputs, &qp, h, u_applied)
            }
        }
        if substituted == 0 && c.substituted_forces > 0 {
            self.force_warning = true;
        }
        self.cache = None;
        Ok(())
    }

    fn take_warning(&mut self) -> Option<String> {
        if !std::mem::take(&mut self.force_warning) {
            return None;
        }
        let u_applied = self.inputs[Input::UApplied.index()];
        Some(format!(
            "u_applied = {u_applied} is not finite: with force_source = input the estimator took \
             the FMU's own force u for this step, and does so for every step whose u_applied is \
             not finite (said once)"
        ))
    }

    fn serialize(&self, out: &mut Vec<u8>) {
        let mut w = Writer(out);
        w.u32(STATE_LAYOUT_VERSION);
        write_params(&mut w, &self.params);
        // x1, x2, x2_dot, x1d, x1d_dot, x1d_ddot, u_applied: the order of [`Input`].
        for &v in &self.inputs {
            w.f64(v);
        }
        w.bool(self.controller.is_some());
        if let Some(c) = &self.controller {
            w.f64(c.phi);
            c.rls.theta.iter().for_each(|&v| w.f64(v));
            w.f64(c.rls.d_hat);
            c.rls.cov.iter().for_each(|&v| w.f64(v));
            w.f64(c.rls.ident.d);
            c.rls.ident.cov.iter().for_each(|&v| w.f64(v));
            c.rls.ident.last_y.iter().for_each(|&v| w.f64(v));
            w.f64(c.rls.ident.second_difference_ms);
            w.u32(c.rls.ident.samples);
            w.u32(c.substituted_forces);
            w.bool(c.previous.is_some());
            if let Some(s) = c.previous {
                [s.x1, s.x2, s.u, s.h].into_iter().for_each(|v| w.f64(v));
            }
        }
    }

    fn deserialize(bytes: &[u8]) -> Result<Self, ModelError> {
        let mut r = Reader::new(bytes);
        let layout = r.u32()?;
        if layout != STATE_LAYOUT_VERSION {
            return Err(ModelError(format!(
                "serialized state has layout version {layout}, this FMU reads {STATE_LAYOUT_VERSION}"
            )));
        }
        // The parameters are taken as they were: a state saved before initialization may hold
        // values that only fmi*ExitInitializationMode judges.
        let params = read_params(&mut r)?;
        let mut inputs = [0.0; Input::COUNT];
        for (i, f) in inputs.iter_mut().enumerate() {
            let v = r.f64()?;
            // A non-finite u_applied is a legal input: "not measured".
            *f = if i == Input::UApplied.index() {
                v
            } else {
                finite(v, "input")?
            };
        }
        let controller = if r.bool()? {
            // After initialization the controller's parameters are the model's (tunable ones
            // are applied to both, fixed ones cannot change), validated when it was built.
            let phi = finite(r.f64()?, "phi")?;
            let mut rls = Rls::new(params.rls, params.model.theta());
            for v in rls
                .theta
                .iter_mut()
                .chain(std::iter::once(&mut rls.d_hat))
                .chain(rls.cov.iter_mut())
                .chain(std::iter::once(&mut rls.ident.d))
                .chain(rls.ident.cov.iter_mut())
                .chain(rls.ident.last_y.iter_mut())
                .chain(std::iter::once(&mut rls.ident.second_difference_ms))
            {
                *v = finite(r.f64()?, "RLS state")?;
            }
            rls.ident.samples = r.u32()?;
            let substituted_forces = r.u32()?;
            let previous = if r.bool()? {
                let s = Sample {
                    x1: finite(r.f64()?, "sample")?,
                    x2: finite(r.f64()?, "sample")?,
                    u: finite(r.f64()?, "sample")?,
                    h: finite(r.f64()?, "sample")?,
                };
                if s.h <= 0.0 {
                    return Err(ModelError(
                        "serialized state is corrupt: step size <= 0".into(),
                    ));
                }
                Some(s)
            } else {
                None
            };
            Some(Controller {
                params,
                phi,
                rls,
                previous,
                substituted_forces,
            })
        } else {
            None
        };
        r.finish()?;
        Ok(Self {
            params,
            inputs,
            controller,
            cache: None,
            force_warning: false,
        })
    }
}

fn finite(v: f64, what: &str) -> Result<f64, ModelError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(ModelError(format!(
            "serialized state is corrupt: non-finite {what}"
        )))
    }
}

fn write_params(w: &mut Writer<'_>, p: &ControllerParams) {
    let mut p = *p;
    for var in &VARIABLES {
        match var.access {
            Access::Param(f) => w.f64(*f(&mut p)),
            Access::IntParam(ip) => w.i32(ip.get(&p)),
            _ => {}
        }
    }
}

fn read_params(r: &mut Reader<'_>) -> Result<ControllerParams, ModelError> {
    let mut p = ControllerParams::default();
    for var in &VARIABLES {
        match var.access {
            Access::Param(f) => *f(&mut p) = finite(r.f64()?, var.name)?,
            Access::IntParam(ip) => {
                let v = r.i32()?;
                if !ip.set(&mut p, v) {
                    return Err(ModelError(format!(
                        "serialized state is corrupt: {} = {v}",
                        var.name
                    )));
                }
            }
            _ => {}
        }
    }
    Ok(p)
}
