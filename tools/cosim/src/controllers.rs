//! One controller interface for the master, [`ControlLaw`], and the controllers behind it:
//! PRNN-ABC through its packaged FMU and the baselines computed in the master, grouped by what
//! they know ([`Knowledge`]).
//!
//! | name | knows | law |
//! |---|---|---|
//! | `prnn-abc-no-rls` | fixed model | the FMU without adaptation (`rls_mode = 0`) |
//! | `exact-qp` | fixed model | `clip(-P/Q)`, the exact QP minimiser the network converges to (eq. 19-23, ERRATA B.3) |
//! | `saturated-backstepping` | fixed model | `clip(-E/B)`, the QP's minimiser for `R = 0` (ERRATA 11, B.3) |
//! | `lqr` | fixed model | `u = clip(u_ff - K z)` on the linearised pole, `K` from the discrete Riccati equation |
//! | `mpc` | fixed model | constrained linear MPC on the same model, Clarabel every period (see [`Mpc`]) |
//! | `prnn-abc-dob` | + disturbance estimate | the FMU with the disturbance estimate alone (`rls_mode = 4`) |
//! | `exact-qp-dob` | + disturbance estimate | `exact-qp` with `A + d-hat` |
//! | `lqr-dob` | + disturbance estimate | `lqr` with the feedforward `-d-hat / b` |
//! | `mpc-dob` | + disturbance estimate | offset-free `mpc`: its prediction carries `d-hat` |
//! | `prnn-abc` | + parameter adaptation | the FMU at its default, the informed estimator (`rls_mode = 5`): `theta2`, `theta3` identified with a prior at the model, `d-hat` as in `prnn-abc-dob` |
//! | `prnn-abc-disturbance-rls` | + parameter adaptation | the FMU with the disturbance RLS (`rls_mode = 3`): `d-hat` and `theta2`, `theta3` in one RLS |
//! | `prnn-abc-robust` | + parameter adaptation | the FMU with the robust estimator (`rls_mode = 2`), no `d-hat` |
//! | `prnn-abc-paper-rls` | + parameter adaptation | the FMU with the paper's estimator (`rls_mode = 1`, eq. 36-40, ERRATA 14-16), no `d-hat` |
//! | `lqr-adaptive` | + parameter adaptation | certainty-equivalence `lqr-dob`: the LQR redesigned on `prnn-abc`'s informed estimates `theta-hat`, with its `d-hat` (see [`LqrAdaptive`]) |
//!
//! The baselines but `lqr-adaptive` use the controller's model as the scenario gives it (the `[controller]` keys
//! `g`, `m_c`, `m`, `l`, the gains `c1`, `c2`, the weights `T`, `R` and the bounds `u_min`,
//! `u_max`; missing keys take the FMU's defaults) and never adapt it. The `-dob` baselines take
//! `d-hat` from [`prnn_abc::observer::DisturbanceObserver`], the disturbance estimate of
//! `rls_mode = 3` with the parameters held at the model (the same code, random walk, `q`, `p0`
//! and acceleration source: the `[controller]` keys `rls_disturbance_drift`, `rls_p0`,
//! `acceleration_source`). `lqr-adaptive` runs the controller crate's informed estimator
//! (`rls_mode = 5`, with the `[controller]` keys `rls_p0`, `rls_disturbance_drift`, `rls_noise`,
//! `rls_prior_spread`, `rls_identification_drift`, `rls_jump_threshold`), fed as the FMU feeds it.

use crate::fmi_import::{Fmu, Instance};
use crate::linear::{dare, Discrete, PoleLinearisation, Weights};
use crate::scenario::{Scenario, StartValue};
use anyhow::{bail, Context, Result};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use nalgebra::{DMatrix, DVector, RowVector2, Vector2};
use prnn_abc::backstepping::{self, Reference};
use prnn_abc::model::{CartPoleState, ModelParams, PoleState, Theta};
use prnn_abc::observer::DisturbanceObserver;
use prnn_abc::qp::Qp;
use prnn_abc::rls::{Rls, RlsMode, RlsParams};
use prnn_abc::{AccelerationSource, ControllerParams};

/// What a controller sees at a communication point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Time in s.
    pub t: f64,
    /// The plant's state.
    pub state: CartPoleState,
    /// The plant's measured pole acceleration in rad/s^2 (used by the FMU with
    /// `acceleration_source = 1` only; [`crate::evaluate::evaluate`] sets 0 otherwise).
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
    /// The settings of `scenario` (the FMU's defaults for missing keys).
    pub fn of(scenario: &Scenario) -> Result<Self> {
        let d = ControllerParams::default();
        let num = |key: &str, default: f64| -> Result<f64> {
            match scenario.controller.get(key) {
                None => Ok(default),
                Some(StartValue::Real(v)) => Ok(*v),
                Some(StartValue::Integer(v)) => Ok(*v as f64),
                Some(StartValue::Boolean(_) | StartValue::Item(_)) => {
                    bail!("controller.{key}: expected a number")
                }
            }
        };
        let acceleration_source = match scenario.controller.get("acceleration_source") {
            None => d.acceleration_source,
            Some(StartValue::Integer(0)) => AccelerationSource::FiniteDifference,
            Some(StartValue::Integer(1)) => AccelerationSource::Measured,
            Some(StartValue::Item(name)) if name == "finite_difference" => {
                AccelerationSource::FiniteDifference
            }
            Some(StartValue::Item(name)) if name == "measured" => AccelerationSource::Measured,
            Some(v) => bail!(
                "controller.acceleration_source = {v}: use 0 (finite_difference) or 1 (measured)"
            ),
        };
        let s = Self {
            model: ModelParams {
                g: num("g", d.model.g)?,
                m_c: num("m_c", d.model.m_c)?,
                m: num("m", d.model.m)?,
                l: num("l", d.model.l)?,
            },
            c1: num("c1", d.c1)?,
            c2: num("c2", d.c2)?,
            t: num("T", d.t)?,
            r: num("R", d.r)?,
            u_min: num("u_min", d.u_min)?,
            u_max: num("u_max", d.u_max)?,
            rls: RlsParams {
                p0: num("rls_p0", d.rls.p0)?,
                disturbance_drift: num("rls_disturbance_drift", d.rls.disturbance_drift)?,
                noise: num("rls_noise", d.rls.noise)?,
                prior_spread: num("rls_prior_spread", d.rls.prior_spread)?,
                identification_drift: num("rls_identification_drift", d.rls.identification_drift)?,
                jump_threshold: num("rls_jump_threshold", d.rls.jump_threshold)?,
                ..d.rls
            },
            acceleration_source,
        };
        if s.u_min >= s.u_max {
            bail!("controller.u_max = {}: must be > u_min", s.u_max);
        }
        s.model
            .validate()
            .map_err(|e| anyhow::anyhow!("controller model: {e}"))?;
        s.rls
            .validate(&|_| false)
            .map_err(|e| anyhow::anyhow!("controller: {e}"))?;
        Ok(s)
    }

    fn clip(&self, u: f64) -> f64 {
        u.clamp(self.u_min, self.u_max)
    }

    /// The backstepping terms and `B` of the controller's model at a measurement, with `d_hat`
    /// (rad/s^2) added to `A` as the FMU's law adds its estimate.
    fn terms(&self, m: &Measurement, d_hat: f64) -> (backstepping::BacksteppingTerms, f64) {
        let pole = PoleState {
            x1: m.state.x1,
            x2: m.state.x2,
        };
        let a = self.model.a(pole) + d_hat;
        let b = self.model.b(pole);
        let terms = backstepping::terms(pole.x1, pole.x2, &m.reference, a, self.c1, self.c2);
        (terms, b)
    }

    /// The disturbance observer of these settings, if `with` holds.
    fn observer(&self, with: bool) -> Option<Dob> {
        with.then(|| Dob {
            observer: DisturbanceObserver::new(&self.model, self.rls, self.acceleration_source),
            last: None,
        })
    }
}

/// A baseline's disturbance observer and the sample it has yet to be fed: the measurement and
/// the applied force of the last communication point, fed once the step that follows is known.
#[derive(Debug, Clone, Copy)]
struct Dob {
    observer: DisturbanceObserver,
    last: Option<(Measurement, f64)>,
}

impl Dob {
    fn d_hat(dob: &Option<Dob>) -> f64 {
        dob.as_ref().map_or(0.0, |d| d.observer.d_hat())
    }

    /// Remembers the measurement and the applied force `u` (N) of a communication point.
    fn record(dob: &mut Option<Dob>, m: &Measurement, u: f64) {
        if let Some(d) = dob {
            d.last = Some((*m, u));
        }
    }

    /// Feeds the recorded point with the step `h` (s) that follows it.
    fn advance(dob: &mut Option<Dob>, h: f64) {
        if let Some(d) = dob {
            if let Some((m, u)) = d.last.take() {
                d.observer.observe(m.state.x1, m.state.x2, m.x2_dot, u, h);
            }
        }
    }
}

/// `exact-qp`: `u = clip(-P/Q, u_min, u_max)` with `P = T B E`, `Q = T B^2 + R` (eq. 19-23,
/// ERRATA B.3), the limit of the network for an infinite rate, with a fixed model;
/// `exact-qp-dob` with `A + d-hat` in `E`.
#[derive(Debug, Clone)]
pub struct ExactQp {
    settings: BaselineSettings,
    dob: Option<Dob>,
}

impl ExactQp {
    /// The law for `settings`, with the disturbance observer if `with_dob`.
    pub fn new(settings: BaselineSettings, with_dob: bool) -> Self {
        Self {
            settings,
            dob: settings.observer(with_dob),
        }
    }
}

impl ControlLaw for ExactQp {
    fn control(&mut self, m: &Measurement) -> Result<Command> {
        let s = &self.settings;
        let (terms, b) = s.terms(m, Dob::d_hat(&self.dob));
        let qp = Qp::new(b, terms.e, s.t, s.r, s.u_min, s.u_max);
        let u = qp.solution();
        Dob::record(&mut self.dob, m, u);
        Ok(Command {
            u,
            u_raw: -qp.p / qp.q,
        })
    }
    fn advance(&mut self, _t: f64, h: f64) -> Result<()> {
        Dob::advance(&mut self.dob, h);
        Ok(())
    }
}

/// `saturated-backstepping`: `u = clip(-E/B, u_min, u_max)`, the QP's minimiser for `R = 0`
/// (ERRATA 11, B.3), with a fixed model.
#[derive(Debug, Clone)]
pub struct SaturatedBackstepping(pub BaselineSettings);

impl ControlLaw for SaturatedBackstepping {
    fn control(&mut self, m: &Measurement) -> Result<Command> {
        let (terms, b) = self.0.terms(m, 0.0);
        let raw = -terms.e / b;
        Ok(Command {
            u: self.0.clip(raw),
            u_raw: raw,
        })
    }
    fn advance(&mut self, _t: f64, _h: f64) -> Result<()> {
        Ok(())
    }
}

/// The error state `z = [x1 - x1d, x2 - x1d']` and the linearised feedforward
/// `u_ff = (x1d'' - a x1d - d_hat) / b` that holds the linear model `x1'' = a x1 + b u + d` on
/// the reference (`d_hat` in rad/s^2; 0 without a disturbance estimate).
fn error_and_feedforward(
    lin: &PoleLinearisation,
    m: &Measurement,
    d_hat: f64,
) -> (Vector2<f64>, f64) {
    let r = &m.reference;
    (
        Vector2::new(m.state.x1 - r.x1d, m.state.x2 - r.x1d_dot),
        (r.x1d_ddot - lin.a * r.x1d - d_hat) / lin.b,
    )
}

/// `lqr`: `u = clip(u_ff - K z)` with the infinite-horizon gain `K` of the exact ZOH
/// discretisation at the communication step (see [`crate::linear`]; weights
/// [`Weights::default`]); `lqr-dob` with the disturbance feedforward `-d-hat / b` in `u_ff`.
#[derive(Debug, Clone)]
pub struct Lqr {
    settings: BaselineSettings,
    lin: PoleLinearisation,
    gain: RowVector2<f64>,
    dob: Option<Dob>,
}

impl Lqr {
    /// The LQR for the controller's model in `settings` at the communication step `h` (s), with
    /// the disturbance observer if `with_dob`.
    pub fn new(settings: BaselineSettings, weights: Weights, h: f64, with_dob: bool) -> Self {
        let lin = PoleLinearisation::of(&settings.model);
        Self {
            settings,
            lin,
            gain: dare(&lin.discretise(h), &weights).1,
            dob: settings.observer(with_dob),
        }
    }

    /// The gain `K` (N/rad, N s/rad), `u = u_ff - K z`.
    pub fn gain(&self) -> RowVector2<f64> {
        self.gain
    }
}

impl ControlLaw for Lqr {
    fn control(&mut self, m: &Measurement) -> Result<Command> {
        let (z, u_ff) = error_and_feedforward(&self.lin, m, Dob::d_hat(&self.dob));
        let raw = u_ff - (self.gain * z)[0];
        let u = self.settings.clip(raw);
        Dob::record(&mut self.dob, m, u);
        Ok(Command { u, u_raw: raw })
    }
    fn advance(&mut self, _t: f64, h: f64) -> Result<()> {
        Dob::advance(&mut self.dob, h);
        Ok(())
    }
}

/// How `lqr-adaptive`'s estimator runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Adaptation {
    /// The informed estimator of `prnn-abc` (`rls_mode = 5`): `theta-hat` and `d-hat` adapt
    /// (the controller `lqr-adaptive`).
    Informed,
    /// `theta-hat` held at the model: the estimator in the disturbance-only mode
    /// (`rls_mode = 4`), which is `lqr-dob`'s disturbance observer, so the law is `lqr-dob`'s.
    Frozen,
}

/// The relative change of any component of `theta-hat` since the last design beyond which
/// [`LqrAdaptive`] solves the Riccati equation again.
pub const REDESIGN_THRESHOLD: f64 = 1e-3;

/// `lqr-adaptive`: certainty-equivalence LQR, `lqr-dob`'s law on the model that the
/// controller crate's informed estimator identifies (the estimates of `prnn-abc`).
///
/// The estimator is [`prnn_abc::rls::Rls`] in [`RlsMode::Informed`] with the scenario's settings
/// (the FMU's defaults otherwise), sampled by [`prnn_abc::observer`] exactly as the FMU's
/// controller and the `-dob` baselines sample theirs: at every communication point it is fed
/// the step that just ended (the finite difference of `x2` with the regressor at the midpoint,
/// or the measured `x2_dot`, and the force applied over the step). It gives `theta-hat` and
/// `d-hat`; before it has data `theta-hat` is the controller's model and `d-hat = 0`.
///
/// The law is `u = clip(u_ff - K z)`, `u_ff = (x1d'' - a x1d - d-hat) / b`, as `lqr-dob`'s, with
/// the linearisation `a`, `b` ([`PoleLinearisation::of_theta`]) and the gain `K` (the DARE
/// solution at the communication step for the scenario's weights, [`dare`]) of the *design*
/// estimate `theta-d`, the `theta-hat` of the last design.
///
/// The redesign rule: after each estimator update (in [`ControlLaw::advance`]) the design is
/// redone, `theta-d = theta-hat`, when some component has moved by more than
/// [`REDESIGN_THRESHOLD`] relative to `theta-d`, `|theta-hat_i - theta-d_i| >
/// 1e-3 |theta-d_i|`; otherwise `a`, `b` and `K` are kept. So `theta-d` never lags `theta-hat`
/// by more than 0.1 % in any component, and a `theta-hat` that stays at the model (the exact
/// model without excitation, or [`Adaptation::Frozen`]) never triggers a design after the first.
/// A design is one linearisation, one ZOH discretisation and one [`dare`] from `P = Q`, iterated
/// to convergence: measured at 1 ms on the default model, about 75 us, the cost of some 200
/// periods of `lqr-dob` with its plant (see [`LqrAdaptive::designs`] for the count). A period
/// without one costs `lqr-dob`'s law plus the informed update: measured over 10 s of
/// `regulation-0.2` (one design), 470 ns a period with the analytic plant against 380 ns for
/// `lqr-dob`; with the controller's `l` 40 % long and `d = 0.1 sin 2t` (93 designs in 10 s),
/// 1.7 us against 0.9 us. Designing every period would cost some 75 us a period.
#[derive(Debug, Clone)]
pub struct LqrAdaptive {
    settings: BaselineSettings,
    weights: Weights,
    h: f64,
    lin: PoleLinearisation,
    gain: RowVector2<f64>,
    designed: Theta,
    estimator: Option<Dob>,
    designs: u64,
}

impl LqrAdaptive {
    /// The law for the controller's model and estimator settings in `settings`, the stage
    /// `weights` and the communication step `h` (s); `adaptation` chooses the estimator. The
    /// first design is on the model.
    pub fn new(
        settings: BaselineSettings,
        weights: Weights,
        h: f64,
        adaptation: Adaptation,
    ) -> Self {
        let mut estimator = settings.observer(true);
        if let (Adaptation::Informed, Some(dob)) = (adaptation, estimator.as_mut()) {
            let params = RlsParams {
                mode: RlsMode::Informed,
                ..settings.rls
            };
            dob.observer.rls = Rls::new(params, settings.model.theta());
        }
        let designed = settings.model.theta();
        let lin = PoleLinearisation::of_theta(&designed, settings.model.g);
        Self {
            settings,
            weights,
            h,
            lin,
            gain: dare(&lin.discretise(h), &weights).1,
            designed,
            estimator,
            designs: 1,
        }
    }

    /// The current estimate `theta-hat = [m/(mc+m), 1/l, 1/(l (mc+m))]` (eq. 36).
    pub fn theta(&self) -> Theta {
        self.estimator
            .as_ref()
            .map_or(self.settings.model.theta(), |d| d.observer.rls.theta)
    }

    /// The current disturbance estimate `d-hat` in rad/s^2.
    pub fn d_hat(&self) -> f64 {
        Dob::d_hat(&self.estimator)
    }

    /// The estimate `theta-d` the law is designed on (the `theta-hat` of the last design).
    pub fn designed_theta(&self) -> Theta {
        self.designed
    }

    /// The linearisation of the design estimate.
    pub fn linearisation(&self) -> PoleLinearisation {
        self.lin
    }

    /// The gain `K` (N/rad, N s/rad) of the design estimate, `u = u_ff - K z`.
    pub fn gain(&self) -> RowVector2<f64> {
        self.gain
    }

    /// How many designs (Riccati solutions) it has made, the first, on the model, included.
    pub fn designs(&self) -> u64 {
        self.designs
    }

    /// Whether `theta` has moved from the design estimate by more than [`REDESIGN_THRESHOLD`]
    /// in some component (relative to the design estimate).
    pub fn needs_design(&self, theta: &Theta) -> bool {
        theta
            .iter()
            .zip(self.designed.iter())
            .any(|(v, d)| (v - d).abs() > REDESIGN_THRESHOLD * d.abs())
    }
}

impl ControlLaw for LqrAdaptive {
    fn control(&mut self, m: &Measurement) -> Result<Command> {
        let (z, u_ff) = error_and_feedforward(&self.lin, m, Dob::d_hat(&self.estimator));
        let raw = u_ff - (self.gain * z)[0];
        let u = self.settings.clip(raw);
        Dob::record(&mut self.estimator, m, u);
        Ok(Command { u, u_raw: raw })
    }
    fn advance(&mut self, _t: f64, h: f64) -> Result<()> {
        Dob::advance(&mut self.estimator, h);
        let theta = self.theta();
        if self.needs_design(&theta) {
            let lin = PoleLinearisation::of_theta(&theta, self.settings.model.g);
            let gain = dare(&lin.discretise(self.h), &self.weights).1;
            if lin.a.is_finite() && lin.b.is_finite() && gain.iter().all(|k| k.is_finite()) {
                self.lin = lin;
                self.gain = gain;
                self.designed = theta;
                self.designs += 1;
            }
        }
        Ok(())
    }
}

/// Prediction settings of the `mpc` baseline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcSettings {
    /// Prediction horizon in s (rounded to whole communication steps).
    pub horizon: f64,
    /// Stage weights (the terminal weight is the DARE solution for them).
    pub weights: Weights,
}

impl Default for MpcSettings {
    /// A 0.5 s horizon, twice the unstable time constant `1/sqrt(a)` of the default model
    /// (0.25 s), with the LQR's weights.
    fn default() -> Self {
        Self {
            horizon: 0.5,
            weights: Weights::default(),
        }
    }
}

/// How the last [`Mpc::solve`] found its move.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MpcPath {
    /// The LQR's predicted forces lie within the bound at every checked step: the QP's
    /// minimiser is `c = 0` and the move is the LQR's, with no solve.
    Unconstrained,
    /// Clarabel solved the QP.
    Solved,
    /// The QP was infeasible (the state cannot be held within the bound over the horizon): the
    /// move is the LQR's, clipped.
    Infeasible,
}

/// The solution of one MPC problem.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcSolution {
    /// The perturbations `c_j` of the LQR move in each block, in N.
    pub c: Vec<f64>,
    /// The first move `v_0 = -K z0 + c_0` in N (the force is `u_ff + v_0`).
    pub first_move: f64,
    /// How it was found.
    pub path: MpcPath,
}

/// `mpc`: constrained linear MPC on the discretised linearisation, predicted at the
/// communication step; `mpc-dob` is offset-free: its prediction model carries `d-hat`.
///
/// The prediction runs at the communication step `h` over the horizon `N h` (0.5 s: 500 steps at
/// 1 ms) in the closed-loop form of dual-mode MPC (J. A. Rossiter, *Model-Based Predictive
/// Control*, 2003, ch. 6): the moves are the LQR's plus a perturbation,
/// `v_k = -K z_k + c_k`, with `K` and `P` the DARE solution at `h` for the LQR's weights, and the
/// perturbations blocked (held over blocks of 1, 2, 4, ... steps: nine variables at 1 ms). For
/// this form the cost `sum_{k<N} (z_k' Q z_k + r v_k^2) + z_N' P z_N` equals
/// `z0' P z0 + (r + Bd' P Bd) sum_k c_k^2` exactly, so the QP is
///
/// ```text
/// min  sum_j L_j c_j^2   s.t.  u_min - u_ff <= v_k <= u_max - u_ff  at the checked steps k,
/// ```
///
/// (`L_j` the block lengths), with the bound checked at every one of the first 20 predicted steps
/// and at every tenth step after (every step at 1 ms would be 1,000 rows). With the bound inactive
/// the minimiser is `c = 0` and the first move is the LQR's to the last bit, whatever the horizon
/// or the blocking; the applied force `u_ff + v_0` is always one of the QP's constraints.
/// `u_ff` (and with it the reference) is held over the horizon. The disturbance enters `x2'`
/// where the force does, so the offset-free prediction `z' = F z + G (v + d-hat / b)` is the same
/// problem with `u_ff` shifted by `-d-hat / b`.
///
/// Clarabel because it is pure Rust (nothing to build besides the crate, no BLAS or C toolchain),
/// permissively licensed, and an interior-point method that returns the solution to 1e-8
/// accuracy, so the bound holds to solver precision. Its KKT structure and symbolic factorisation
/// are kept across periods and only `b` is updated in place (`update_b`); the linear term is zero.
pub struct Mpc {
    settings: BaselineSettings,
    lin: PoleLinearisation,
    prediction: Discrete,
    gain: RowVector2<f64>,
    blocks: Vec<usize>,
    /// The predicted steps whose force is constrained.
    checked: Vec<usize>,
    /// `v_k = rows[i] z0 + moves[i] c` for the checked step `k = checked[i]`.
    rows: DMatrix<f64>,
    moves: DMatrix<f64>,
    solver: DefaultSolver<f64>,
    b: Vec<f64>,
    dob: Option<Dob>,
    /// Periods solved by Clarabel.
    pub solves: u64,
    /// Interior-point iterations over all solves.
    pub iterations: u64,
    /// Periods whose LQR prediction stayed within the bound (no solve).
    pub unconstrained: u64,
    /// Periods with an infeasible QP (the clipped LQR move applied).
    pub infeasible: u64,
}

/// The block lengths for a horizon of `n` steps: 1, 2, 4, ... with the last one cut to fit.
pub fn move_blocks(n: usize) -> Vec<usize> {
    let mut blocks = Vec::new();
    let (mut len, mut total) = (1, 0);
    while total < n {
        let l = len.min(n - total);
        blocks.push(l);
        total += l;
        len *= 2;
    }
    blocks
}

impl Mpc {
    /// The MPC for the controller's model and bounds in `settings` at the communication step
    /// `h` (s), with the disturbance observer if `with_dob`.
    pub fn new(
        settings: BaselineSettings,
        mpc: MpcSettings,
        h: f64,
        with_dob: bool,
    ) -> Result<Self> {
        let lin = PoleLinearisation::of(&settings.model);
        let d = lin.discretise(h);
        let (p, k) = dare(&d, &mpc.weights);
        let n = ((mpc.horizon / h).round() as usize).max(1);
        let blocks = move_blocks(n);
        let block_of: Vec<usize> = blocks
            .iter()
            .enumerate()
            .flat_map(|(j, &l)| std::iter::repeat_n(j, l))
            .collect();
        let checked: Vec<usize> = (0..n).filter(|&k| k < 20 || k % 10 == 0).collect();
        let nb = blocks.len();
        let closed = d.ad - d.bd * k;
        // z_k = Sx_k z0 + Su_k c, v_k = -K z_k + c_{b(k)}.
        let mut rows = DMatrix::zeros(checked.len(), 2);
        let mut moves = DMatrix::zeros(checked.len(), nb);
        let mut sx = nalgebra::Matrix2::identity();
        let mut su = DMatrix::<f64>::zeros(2, nb);
        let mut next = 0;
        for step in 0..n {
            if checked.get(next) == Some(&step) {
                let r = -k * sx;
                rows.set_row(next, &DMatrix::from_row_slice(1, 2, r.as_slice()).row(0));
                let mut m = -(DMatrix::from_row_slice(1, 2, k.as_slice()) * &su);
                m[(0, block_of[step])] += 1.0;
                moves.set_row(next, &m.row(0));
                next += 1;
            }
            sx = closed * sx;
            let closed_d = DMatrix::from_column_slice(2, 2, closed.as_slice());
            let mut su_next = closed_d * &su;
            su_next[(0, block_of[step])] += d.bd[0];
            su_next[(1, block_of[step])] += d.bd[1];
            su = su_next;
        }
        let weight = mpc.weights.r + (d.bd.transpose() * p * d.bd)[0];
        // 1/2 c' P c with P = diag(2 L_j (r + Bd' P Bd)).
        let hess = CscMatrix::new(
            nb,
            nb,
            (0..=nb).collect(),
            (0..nb).collect(),
            blocks.iter().map(|&l| 2.0 * l as f64 * weight).collect(),
        );
        let m = checked.len();
        // [M; -M] c <= [u_max - u_ff - R z0; R z0 - (u_min - u_ff)].
        let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
        for j in 0..nb {
            for i in 0..m {
                if moves[(i, j)] != 0.0 {
                    rowval.push(i);
                    nzval.push(moves[(i, j)]);
                }
            }
            for i in 0..m {
                if moves[(i, j)] != 0.0 {
                    rowval.push(m + i);
                    nzval.push(-moves[(i, j)]);
                }
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(2 * m, nb, colptr, rowval, nzval);
        let b: Vec<f64> = (0..2 * m)
            .map(|i| {
                if i < m {
                    settings.u_max
                } else {
                    -settings.u_min
                }
            })
            .collect();
        let clarabel_settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .build()
            .map_err(|e| anyhow::anyhow!("Clarabel settings: {e:?}"))?;
        let solver = DefaultSolver::new(
            &hess,
            &vec![0.0; nb],
            &a,
            &b,
            &[NonnegativeConeT(2 * m)],
            clarabel_settings,
        )
        .map_err(|e| anyhow::anyhow!("Clarabel set-up: {e:?}"))?;
        Ok(Self {
            settings,
            lin,
            prediction: d,
            gain: k,
            blocks,
            checked,
            rows,
            moves,
            solver,
            b,
            dob: settings.observer(with_dob),
            solves: 0,
            iterations: 0,
            unconstrained: 0,
            infeasible: 0,
        })
    }

    /// The prediction model (at the communication step).
    pub fn prediction(&self) -> &Discrete {
        &self.prediction
    }

    /// The LQR gain `K` the moves perturb (N/rad, N s/rad).
    pub fn gain(&self) -> RowVector2<f64> {
        self.gain
    }

    /// The block lengths of the perturbations, in steps.
    pub fn blocks(&self) -> &[usize] {
        &self.blocks
    }

    /// The predicted steps whose force is constrained.
    pub fn checked_steps(&self) -> &[usize] {
        &self.checked
    }

    /// Solves the problem for error `z0` and feedforward `u_ff` (N).
    pub fn solve(&mut self, z0: Vector2<f64>, u_ff: f64) -> Result<MpcSolution> {
        let m = self.checked.len();
        let free = &self.rows * DVector::from_column_slice(z0.as_slice());
        let lqr_move = free[0];
        for i in 0..m {
            self.b[i] = self.settings.u_max - u_ff - free[i];
            self.b[m + i] = free[i] - (self.settings.u_min - u_ff);
        }
        let nb = self.blocks.len();
        if self.b.iter().all(|&v| v >= 0.0) {
            self.unconstrained += 1;
            return Ok(MpcSolution {
                c: vec![0.0; nb],
                first_move: lqr_move,
                path: MpcPath::Unconstrained,
            });
        }
        self.solver
            .update_b(&self.b)
            .map_err(|e| anyhow::anyhow!("Clarabel update_b: {e:?}"))?;
        self.solver.solve();
        self.iterations += u64::from(self.solver.info.iterations);
        match self.solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                self.solves += 1;
                let c = self.solver.solution.x.clone();
                let first_move = lqr_move + (self.moves.row(0) * DVector::from_column_slice(&c))[0];
                Ok(MpcSolution {
                    c,
                    first_move,
                    path: MpcPath::Solved,
                })
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                self.infeasible += 1;
                let first_move =
                    (u_ff + lqr_move).clamp(self.settings.u_min, self.settings.u_max) - u_ff;
                Ok(MpcSolution {
                    c: vec![0.0; nb],
                    first_move,
                    path: MpcPath::Infeasible,
                })
            }
            s => bail!("mpc: Clarabel returned {s:?}"),
        }
    }
}

impl ControlLaw for Mpc {
    fn control(&mut self, m: &Measurement) -> Result<Command> {
        let (z, u_ff) = error_and_feedforward(&self.lin, m, Dob::d_hat(&self.dob));
        let solution = self
            .solve(z, u_ff)
            .with_context(|| format!("at t = {} s", m.t))?;
        let raw = u_ff + solution.first_move;
        let u = self.settings.clip(raw);
        Dob::record(&mut self.dob, m, u);
        Ok(Command { u, u_raw: raw })
    }
    fn advance(&mut self, _t: f64, h: f64) -> Result<()> {
        Dob::advance(&mut self.dob, h);
        Ok(())
    }
}

/// PRNN-ABC through an instance of the packaged FMU: sets `x1, x2, x2_dot, x1d, x1d_dot,
/// x1d_ddot`, reads `u` and `u_prnn`, and steps the FMU.
pub struct FmuLaw<'a> {
    instance: Instance<'a>,
    /// `x1, x2, x2_dot, x1d, x1d_dot, x1d_ddot` and, when the law feeds the measured force,
    /// `u_applied`.
    inputs: [u32; 7],
    /// Whether the law feeds `u_applied` (the scenario's `force_source = input`, and the FMU
    /// has the input).
    measured_force: bool,
    /// The force in N held on the plant over the step that ends at the next point (0 N before
    /// the first step), as [`ControlLaw::applied`] told it.
    held: f64,
    outputs: [u32; 2],
}

impl<'a> FmuLaw<'a> {
    /// A new instance of `fmu` with the scenario's controller start values, `rls_mode` (if given)
    /// and the first measurement as its inputs at initialization. With `force_source = input`
    /// among the start values and an input `u_applied` in the FMU, every point also sets
    /// `u_applied` to the force held on the plant over the step that just ended.
    pub fn new(
        fmu: &'a Fmu,
        scenario: &Scenario,
        rls_mode: Option<i32>,
        first: &Measurement,
    ) -> Result<Self> {
        let mut instance = fmu.instantiate("controller", false)?;
        instance.enter_initialization(0.0, Some(scenario.stop_time))?;
        for (key, value) in &scenario.controller {
            if key == "rls_mode" && rls_mode.is_some() {
                continue;
            }
            instance
                .set_start_value(key, &value.to_string())
                .with_context(|| format!("scenario key controller.{key}"))?;
        }
        if let Some(mode) = rls_mode {
            instance.set_start_value("rls_mode", &mode.to_string())?;
        }
        let vr = |n: &str| fmu.variable(n).map(|v| v.vr);
        let u_applied = fmu
            .variable("u_applied")
            .ok()
            .filter(|v| v.causality == "input" && scenario.measured_force());
        let mut law = Self {
            inputs: [
                vr("x1")?,
                vr("x2")?,
                vr("x2_dot")?,
                vr("x1d")?,
                vr("x1d_dot")?,
                vr("x1d_ddot")?,
                u_applied.map_or(0, |v| v.vr),
            ],
            measured_force: u_applied.is_some(),
            held: 0.0,
            outputs: [vr("u")?, vr("u_prnn")?],
            instance,
        };
        law.set_inputs(first)?;
        law.instance.exit_initialization()?;
        Ok(law)
    }

    fn set_inputs(&mut self, m: &Measurement) -> Result<()> {
        let r = &m.reference;
        let values = [
            m.state.x1, m.state.x2, m.x2_dot, r.x1d, r.x1d_dot, r.x1d_ddot, self.held,
        ];
        let n = if self.measured_force { 7 } else { 6 };
        self.instance.set_real(&self.inputs[..n], &values[..n])
    }
}

impl ControlLaw for FmuLaw<'_> {
    fn control(&mut self, m: &Measurement) -> Result<Command> {
        self.set_inputs(m)?;
        let mut out = [0.0; 2];
        self.instance.get_real(&self.outputs, &mut out)?;
        Ok(Command {
            u: out[0],
            u_raw: out[1],
        })
    }
    fn advance(&mut self, t: f64, h: f64) -> Result<()> {
        self.instance.do_step(t, h)
    }
    fn applied(&mut self, u: f64) {
        self.held = u;
    }
}

/// The controller `kind` for `scenario`; the PRNN-ABC variants need the packaged `fmu`.
pub fn make_law<'a>(
    kind: ControllerKind,
    fmu: Option<&'a Fmu>,
    scenario: &Scenario,
    first: &Measurement,
) -> Result<Box<dyn ControlLaw + 'a>> {
    if let Some(mode) = kind.rls_mode() {
        let fmu = fmu.with_context(|| format!("{} needs the packaged FMU", kind.name()))?;
        return Ok(Box::new(FmuLaw::new(fmu, scenario, Some(mode), first)?));
    }
    let s = BaselineSettings::of(scenario)?;
    let dob = kind.estimates_disturbance();
    let h = scenario.step_size;
    Ok(match kind {
        ControllerKind::ExactQp | ControllerKind::ExactQpDob => Box::new(ExactQp::new(s, dob)),
        ControllerKind::SaturatedBackstepping => Box::new(SaturatedBackstepping(s)),
        ControllerKind::Lqr | ControllerKind::LqrDob => {
            Box::new(Lqr::new(s, scenario.lqr_weights, h, dob))
        }
        ControllerKind::LqrAdaptive => Box::new(LqrAdaptive::new(
            s,
            scenario.lqr_weights,
            h,
            Adaptation::Informed,
        )),
        ControllerKind::Mpc | ControllerKind::MpcDob => {
            let mpc = MpcSettings {
                weights: scenario.lqr_weights,
                ..MpcSettings::default()
            };
            Box::new(Mpc::new(s, mpc, h, dob)?)
        }
        other => bail!("{} runs through the FMU", other.name()),
    })
}
