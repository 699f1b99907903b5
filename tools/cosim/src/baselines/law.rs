//! What every controller of the room stands on: the [`ControlLaw`] interface and its
//! measurement and command, [`ControllerKind`] and what each knows, and the one reading of the
//! `[controller]` table by the FMU's own variable table.

use crate::scenario::{Scenario, StartValue, ValueKind};
use anyhow::{anyhow, bail, Context, Result};
use fmi_export::access::{check_integer, check_real};
use fmi_export::{Causality, CoSimModel, VarType, Variable};
use prnn_abc::backstepping::{self as law, Reference};
use prnn_abc::model::{CartPoleState, ModelParams, PoleState};
use prnn_abc::observer::DisturbanceObserver;
use prnn_abc::rls::RlsParams;
use prnn_abc::{AccelerationSource, ControllerParams};
use prnn_abc_fmu::model::{Access as TableAccess, VARIABLES};
use prnn_abc_fmu::PrnnAbcModel;
use std::collections::{BTreeMap, BTreeSet};

/// What a controller sees at a communication point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Time in s.
    pub t: f64,
    /// The plant's state.
    pub state: CartPoleState,
    /// The plant's measured pole acceleration in rad/s^2 (used by the FMU with
    /// `acceleration_source = 1` only; [`crate::master::evaluate::evaluate`] sets 0 otherwise).
    pub x2_dot: f64,
    /// The reference at `t`.
    pub reference: Reference,
}

/// A controller's command at a communication point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Command {
    /// The force applied to the plant over the next step, in N.
    pub u: f64,
    /// The raw command before any clipping, in N (`u_prnn` for PRNN-ABC, `-P/Q`, `-E/B`,
    /// `u_ff - K z`, the MPC's first move).
    pub u_raw: f64,
}

impl Command {
    /// The names a run records a command under: `u`, `u_raw`.
    pub const NAMES: [&'static str; 2] = ["u", "u_raw"];
}

/// The master's one controller interface: a command at every communication point, then an
/// advance over the step.
pub trait ControlLaw {
    /// The command for the measurement at a communication point.
    fn control(&mut self, m: &Measurement) -> Result<Command>;
    /// Advances from communication point `t` by `h` seconds (after [`ControlLaw::control`] at
    /// `t`).
    fn advance(&mut self, t: f64, h: f64) -> Result<()>;
    /// Tells the law the force in N that the plant holds over the step that follows the last
    /// [`ControlLaw::control`] (the command, as applied). Only a law that measures the applied
    /// force uses it (the FMU with `force_source = input`); the default ignores it.
    fn applied(&mut self, u: f64) {
        let _ = u;
    }
    /// The names of the outputs a run records at each point: [`Command::NAMES`] unless the law
    /// has outputs of its own ([`ControlLaw::outputs`]).
    fn output_names(&self) -> Vec<String> {
        Command::NAMES.iter().map(|s| s.to_string()).collect()
    }
    /// The values of [`ControlLaw::output_names`] at the last [`ControlLaw::control`]; `None`
    /// (the default): the command's `u` and `u_raw`.
    fn outputs(&self) -> Option<&[f64]> {
        None
    }
}

/// The controllers the master can run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ControllerKind {
    /// The FMU at its default, the informed estimator.
    PrnnAbc,
    /// The FMU with the disturbance RLS.
    PrnnAbcDisturbanceRls,
    /// The FMU with the robust estimator.
    PrnnAbcRobust,
    /// The FMU with the paper's estimator.
    PrnnAbcPaperRls,
    /// The FMU without adaptation.
    PrnnAbcNoRls,
    /// `clip(-P/Q)`.
    ExactQp,
    /// `clip(-E/B)`.
    SaturatedBackstepping,
    /// Discrete LQR on the linearised pole, output clipped.
    Lqr,
    /// Constrained linear MPC.
    Mpc,
    /// The FMU with the disturbance estimate alone.
    PrnnAbcDob,
    /// `clip(-P/Q)` with `A + d-hat`.
    ExactQpDob,
    /// The LQR with the disturbance feedforward.
    LqrDob,
    /// Offset-free MPC.
    MpcDob,
    /// The LQR with the disturbance feedforward, redesigned on the informed estimates.
    LqrAdaptive,
}

/// What a controller knows beyond the fixed model it is given: the report's groups.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Knowledge {
    /// The fixed model only.
    FixedModel,
    /// The fixed model plus the disturbance estimate `d-hat`.
    DisturbanceEstimate,
    /// Adapted model parameters (with `d-hat` in `prnn-abc`).
    ParameterAdaptation,
}

impl Knowledge {
    /// The groups in the report's order.
    pub const ALL: [Knowledge; 3] = [
        Self::FixedModel,
        Self::DisturbanceEstimate,
        Self::ParameterAdaptation,
    ];

    /// The group's heading.
    pub fn title(self) -> &'static str {
        match self {
            Self::FixedModel => "fixed model",
            Self::DisturbanceEstimate => "fixed model + disturbance estimate",
            Self::ParameterAdaptation => "parameter adaptation",
        }
    }
}

impl ControllerKind {
    /// Every controller, in the report's order (by [`Knowledge`]).
    pub const ALL: [ControllerKind; 14] = [
        Self::PrnnAbcNoRls,
        Self::ExactQp,
        Self::SaturatedBackstepping,
        Self::Lqr,
        Self::Mpc,
        Self::PrnnAbcDob,
        Self::ExactQpDob,
        Self::LqrDob,
        Self::MpcDob,
        Self::PrnnAbc,
        Self::PrnnAbcDisturbanceRls,
        Self::PrnnAbcRobust,
        Self::PrnnAbcPaperRls,
        Self::LqrAdaptive,
    ];

    /// What it knows.
    pub fn knowledge(self) -> Knowledge {
        match self {
            Self::PrnnAbcNoRls
            | Self::ExactQp
            | Self::SaturatedBackstepping
            | Self::Lqr
            | Self::Mpc => Knowledge::FixedModel,
            Self::PrnnAbcDob | Self::ExactQpDob | Self::LqrDob | Self::MpcDob => {
                Knowledge::DisturbanceEstimate
            }
            Self::PrnnAbc
            | Self::PrnnAbcDisturbanceRls
            | Self::PrnnAbcRobust
            | Self::PrnnAbcPaperRls
            | Self::LqrAdaptive => Knowledge::ParameterAdaptation,
        }
    }

    /// Whether it uses a disturbance estimate `d-hat` (the `-dob` controllers, `prnn-abc`,
    /// `prnn-abc-disturbance-rls` and `lqr-adaptive`).
    pub fn estimates_disturbance(self) -> bool {
        matches!(
            self,
            Self::PrnnAbc
                | Self::PrnnAbcDisturbanceRls
                | Self::PrnnAbcDob
                | Self::ExactQpDob
                | Self::LqrDob
                | Self::MpcDob
                | Self::LqrAdaptive
        )
    }

    /// Its name in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::PrnnAbc => "prnn-abc",
            Self::PrnnAbcDisturbanceRls => "prnn-abc-disturbance-rls",
            Self::PrnnAbcRobust => "prnn-abc-robust",
            Self::PrnnAbcPaperRls => "prnn-abc-paper-rls",
            Self::PrnnAbcNoRls => "prnn-abc-no-rls",
            Self::ExactQp => "exact-qp",
            Self::SaturatedBackstepping => "saturated-backstepping",
            Self::Lqr => "lqr",
            Self::Mpc => "mpc",
            Self::PrnnAbcDob => "prnn-abc-dob",
            Self::ExactQpDob => "exact-qp-dob",
            Self::LqrDob => "lqr-dob",
            Self::MpcDob => "mpc-dob",
            Self::LqrAdaptive => "lqr-adaptive",
        }
    }

    /// The FMU's `rls_mode` for the PRNN-ABC variants, `None` for the baselines.
    pub fn rls_mode(self) -> Option<i32> {
        match self {
            Self::PrnnAbc => Some(5),
            Self::PrnnAbcDisturbanceRls => Some(3),
            Self::PrnnAbcRobust => Some(2),
            Self::PrnnAbcPaperRls => Some(1),
            Self::PrnnAbcNoRls => Some(0),
            Self::PrnnAbcDob => Some(4),
            _ => None,
        }
    }
}

/// The words the report uses for each controller.
impl ControllerKind {
    /// Its control law in one sentence, as the report's table of controllers gives it.
    pub fn description(self) -> &'static str {
        match self {
            Self::PrnnAbcNoRls => "the FMU without adaptation (`rls_mode = 0`)",
            Self::ExactQp => "`clip(-P/Q)`: the QP's exact minimiser, the network's limit for an infinite rate (ERRATA B.3)",
            Self::SaturatedBackstepping => "`clip(-E/B)`: the QP's minimiser for R = 0 (ERRATA 11, B.3)",
            Self::Lqr => "`clip(u_ff - K z)`, z = (x1 - x1d, x2 - x1d'), K from the discrete Riccati equation of the exact ZOH discretisation at the communication step; Q = diag(100, 1), r = 0.01 (Bryson: 0.1 rad, 1 rad/s, 10 N), u_ff the linearised feedforward",
            Self::Mpc => "linear MPC predicted at the communication step over 0.5 s, in the closed-loop form `v = -K z + c` with the LQR's K and the DARE solution as terminal weight, c blocked 1, 2, 4, ... steps, the bound a hard constraint; unconstrained its move is the LQR's. Clarabel when the bound binds",
            Self::PrnnAbcDob => "the FMU with the disturbance estimate alone (`rls_mode = 4`): A + d-hat in the law",
            Self::ExactQpDob => "`exact-qp` with A + d-hat",
            Self::LqrDob => "`lqr` with the disturbance feedforward -d-hat / b",
            Self::MpcDob => "offset-free `mpc`: the prediction carries d-hat (the feedforward -d-hat / b)",
            Self::PrnnAbc => "the FMU at its default, the informed estimator (`rls_mode = 5`): theta2, theta3 from a Kalman filter with a prior at the model, a drifting disturbance and a jump test; d-hat as in `prnn-abc-dob` at those parameters (beyond the paper)",
            Self::PrnnAbcDisturbanceRls => "the FMU with the disturbance RLS (`rls_mode = 3`): d-hat and theta2, theta3 in one RLS (beyond the paper)",
            Self::PrnnAbcRobust => "the FMU, robust RLS (`rls_mode = 2`: theta1 fixed, box projection, bounded covariance), no d-hat",
            Self::PrnnAbcPaperRls => "the FMU, the paper's RLS (`rls_mode = 1`, eq. 36-40 as corrected by ERRATA 14-16), no d-hat",
            Self::LqrAdaptive => "certainty-equivalence `lqr-dob`: K and the feedforward redesigned (DARE) on the informed estimator's theta-hat whenever it moves by more than 0.1 %, with its d-hat (the estimates of `prnn-abc`, computed in the master)",
        }
    }
}

impl std::fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for ControllerKind {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .with_context(|| {
                let names: Vec<_> = Self::ALL.iter().map(|k| k.name()).collect();
                format!("unknown controller {s:?}: use one of {}", names.join(", "))
            })
    }
}

/// The row of the controller's variable table (crate `prnn-abc-fmu`, the table the packaged
/// FMU serves) called `name`; refused as the FMU refuses it.
fn table_row(name: &str) -> Result<&'static Variable<TableAccess>> {
    VARIABLES
        .iter()
        .find(|v| v.name == name)
        .ok_or_else(|| anyhow!("PrnnAbc has no variable called {name}"))
}

/// The start value of the text `text` (of `--start NAME=VALUE`) for the controller's variable
/// `name`, typed by its declared type in the FMU's variable table: the value a scenario file's
/// `[controller]` table gives for the same literal.
pub fn parse_controller_start(name: &str, text: &str) -> Result<StartValue> {
    let kind = match table_row(name)?.var_type {
        VarType::Real => ValueKind::Real,
        VarType::Integer => ValueKind::Integer,
        VarType::Enumeration(_) => ValueKind::Enumeration,
    };
    StartValue::parse(name, text, kind)
}

/// Sets `value` on the variable `name` of `model` after the checks the FMU's setter makes:
/// the variable exists and may be set before initialization, the value has its type, a Real
/// is finite and within the declared range ([`prnn_abc::limits`]), an enumeration takes one of
/// its items (by name or value). The messages are the FMU's.
fn set_checked(model: &mut PrnnAbcModel, name: &str, value: &StartValue) -> Result<()> {
    let row = table_row(name)?;
    match row.causality {
        Causality::Output => bail!("{name} is an output and cannot be set"),
        Causality::Independent => bail!("{name} is the independent variable and cannot be set"),
        _ => {}
    }
    let not_valid = || anyhow!("start value {name}={value}: not a valid {:?}", row.var_type);
    match row.var_type {
        VarType::Real => {
            let v = value.as_real().ok_or_else(not_valid)?;
            check_real(row, v).map_err(|e| anyhow!("{e}"))?;
            model.set_real(row, v);
        }
        VarType::Integer => {
            let StartValue::Integer(v) = value else {
                return Err(not_valid());
            };
            let v = check_integer(row, *v).map_err(|e| anyhow!("{e}"))?;
            model.set_integer(row, v);
        }
        VarType::Enumeration(e) => {
            let refuse = || {
                let listed: Vec<String> = e
                    .items
                    .iter()
                    .map(|i| format!("{} ({})", i.name, i.value))
                    .collect();
                anyhow!(
                    "start value {name}={value}: not an item of {name}: use one of {}",
                    listed.join(", ")
                )
            };
            let item = match value {
                StartValue::Item(text) => e.items.iter().find(|i| i.name == text),
                StartValue::Integer(v) => e.item(*v),
                StartValue::Real(_) | StartValue::Boolean(_) => None,
            };
            model.set_integer(row, item.ok_or_else(refuse)?.value);
        }
    }
    Ok(())
}

/// Checks one start value of the controller on its own (as the FMU checks a set of start values, against the
/// table's defaults for the rest), e.g. a `--start` before it joins a scenario's.
pub fn check_controller_start(name: &str, value: &StartValue) -> Result<()> {
    set_checked(&mut <PrnnAbcModel as CoSimModel>::new(), name, value)
}

/// The controller's parameters for the start values `starts` (a scenario's `[controller]`
/// table), decoded once by the FMU's own variable table for every controller, the FMU's and
/// the baselines alike: each value is checked and set as the FMU's setter does
/// ([`check_controller_start`]), then the whole set is judged as the FMU judges it at the end
/// of initialization ([`ControllerParams::validate_blaming`]: `u_min < u_max`, the model, the
/// estimator), with the FMU's messages, naming the variable. `rls_mode`, if given, replaces the
/// table's `rls_mode` (a PRNN-ABC variant's estimator). Missing keys keep the table's
/// defaults.
pub fn controller_params(
    starts: &BTreeMap<String, StartValue>,
    rls_mode: Option<i32>,
) -> Result<ControllerParams> {
    let mut model = <PrnnAbcModel as CoSimModel>::new();
    let mut set = BTreeSet::new();
    for (key, value) in starts {
        if key == "rls_mode" && rls_mode.is_some() {
            continue;
        }
        set_checked(&mut model, key, value)
            .with_context(|| format!("scenario key controller.{key}"))?;
        set.insert(key.as_str());
    }
    if let Some(mode) = rls_mode {
        set_checked(&mut model, "rls_mode", &StartValue::Integer(mode.into()))?;
        set.insert("rls_mode");
    }
    model
        .exit_initialization(&|name| set.contains(name))
        .map_err(|e| anyhow!("the controller's start values: {e}"))?;
    Ok(model.params)
}

/// The parameters the baselines take from a scenario's `[controller]` table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaselineSettings {
    /// The controller's model.
    pub model: ModelParams,
    /// Backstepping gain `c1` in 1/s.
    pub c1: f64,
    /// Backstepping gain `c2` in 1/s.
    pub c2: f64,
    /// Tracking weight `T` (eq. 19).
    pub t: f64,
    /// Effort weight `R` (eq. 19) in (rad/s^2)^2/N^2.
    pub r: f64,
    /// Lower force bound in N.
    pub u_min: f64,
    /// Upper force bound in N.
    pub u_max: f64,
    /// The estimator settings the disturbance observer takes its random walk
    /// (`rls_disturbance_drift`, 1/s) and initial variance (`rls_p0`) from; `lqr-adaptive`'s
    /// informed estimator takes the informed mode's settings too (`rls_noise`,
    /// `rls_prior_spread`, `rls_identification_drift`, `rls_jump_threshold`).
    pub rls: RlsParams,
    /// Where the disturbance observer's acceleration comes from (`acceleration_source`).
    pub acceleration_source: AccelerationSource,
}

impl BaselineSettings {
    /// The settings of `scenario`: its `[controller]` start values decoded by the FMU's own
    /// variable table ([`controller_params`]), the table's defaults for missing keys.
    pub fn of(scenario: &Scenario) -> Result<Self> {
        Ok(Self::from_params(&controller_params(
            &scenario.controller,
            None,
        )?))
    }

    /// The settings the baselines take of the controller's parameters.
    pub fn from_params(p: &ControllerParams) -> Self {
        Self {
            model: p.model,
            c1: p.c1,
            c2: p.c2,
            t: p.t,
            r: p.r,
            u_min: p.u_min,
            u_max: p.u_max,
            rls: p.rls,
            acceleration_source: p.acceleration_source,
        }
    }

    pub(super) fn clip(&self, u: f64) -> f64 {
        u.clamp(self.u_min, self.u_max)
    }

    /// The backstepping terms and `B` of the controller's model at a measurement, with `d_hat`
    /// (rad/s^2) added to `A` as the FMU's law adds its estimate.
    pub(super) fn terms(&self, m: &Measurement, d_hat: f64) -> (law::BacksteppingTerms, f64) {
        let pole = PoleState {
            x1: m.state.x1,
            x2: m.state.x2,
        };
        let a = self.model.a(pole) + d_hat;
        let b = self.model.b(pole);
        let terms = law::terms(pole.x1, pole.x2, &m.reference, a, self.c1, self.c2);
        (terms, b)
    }

    /// The disturbance observer of these settings, if `with` holds.
    pub(super) fn observer(&self, with: bool) -> Option<Dob> {
        with.then(|| Dob {
            observer: DisturbanceObserver::new(&self.model, self.rls, self.acceleration_source),
            last: None,
        })
    }
}

/// A baseline's disturbance observer and the sample it has yet to be fed: the measurement and
/// the applied force of the last communication point, fed once the step that follows is known.
#[derive(Debug, Clone, Copy)]
pub(super) struct Dob {
    pub(super) observer: DisturbanceObserver,
    pub(super) last: Option<(Measurement, f64)>,
}

impl Dob {
    pub(super) fn d_hat(dob: &Option<Dob>) -> f64 {
        dob.as_ref().map_or(0.0, |d| d.observer.d_hat())
    }

    /// Remembers the measurement and the applied force `u` (N) of a communication point.
    pub(super) fn record(dob: &mut Option<Dob>, m: &Measurement, u: f64) {
        if let Some(d) = dob {
            d.last = Some((*m, u));
        }
    }

    /// Feeds the recorded point with the step `h` (s) that follows it.
    pub(super) fn advance(dob: &mut Option<Dob>, h: f64) {
        if let Some(d) = dob {
            if let Some((m, u)) = d.last.take() {
                d.observer.observe(m.state.x1, m.state.x2, m.x2_dot, u, h);
            }
        }
    }
}
