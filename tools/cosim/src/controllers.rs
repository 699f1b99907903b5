//! One controller interface for the master, [`ControlLaw`], and the controllers behind it:
//! PRNN-ABC through its packaged FMU and four baselines computed in the master.
//!
//! | name | law |
//! |---|---|
//! | `prnn-abc` | the FMU with its default estimator, the disturbance RLS (`rls_mode = 3`) |
//! | `prnn-abc-robust` | the FMU with the robust estimator (`rls_mode = 2`) |
//! | `prnn-abc-paper-rls` | the FMU with the paper's estimator (`rls_mode = 1`, eq. 36-40, ERRATA 14-16) |
//! | `prnn-abc-no-rls` | the FMU without adaptation (`rls_mode = 0`) |
//! | `exact-qp` | `clip(-P/Q)`, the exact QP minimiser the network converges to (eq. 19-23, ERRATA B.3) |
//! | `saturated-backstepping` | `clip(-E/B)`, the QP's minimiser for `R = 0` (ERRATA 11, B.3) |
//! | `lqr` | `u = clip(u_ff - K z)` on the linearised pole, `K` from the discrete Riccati equation |
//! | `mpc` | constrained linear MPC on the same model, Clarabel every period (see [`Mpc`]) |
//!
//! The baselines use the controller's model as the scenario gives it (the `[controller]` keys
//! `g`, `m_c`, `m`, `l`, the gains `c1`, `c2`, the weights `T`, `R` and the bounds `u_min`,
//! `u_max`; missing keys take the FMU's defaults) and never adapt it.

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
use prnn_abc::model::{CartPoleState, ModelParams, PoleState};
use prnn_abc::qp::Qp;
use prnn_abc::ControllerParams;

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
}

/// The controllers the master can run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ControllerKind {
    /// The FMU with its default estimator (the disturbance RLS).
    PrnnAbc,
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
}

impl ControllerKind {
    /// Every controller, in the report's order.
    pub const ALL: [ControllerKind; 8] = [
        Self::PrnnAbc,
        Self::PrnnAbcRobust,
        Self::PrnnAbcPaperRls,
        Self::PrnnAbcNoRls,
        Self::ExactQp,
        Self::SaturatedBackstepping,
        Self::Lqr,
        Self::Mpc,
    ];

    /// Its name in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Self::PrnnAbc => "prnn-abc",
            Self::PrnnAbcRobust => "prnn-abc-robust",
            Self::PrnnAbcPaperRls => "prnn-abc-paper-rls",
            Self::PrnnAbcNoRls => "prnn-abc-no-rls",
            Self::ExactQp => "exact-qp",
            Self::SaturatedBackstepping => "saturated-backstepping",
            Self::Lqr => "lqr",
            Self::Mpc => "mpc",
        }
    }

    /// The FMU's `rls_mode` for the PRNN-ABC variants, `None` for the baselines.
    pub fn rls_mode(self) -> Option<i32> {
        match self {
            Self::PrnnAbc => Some(3),
            Self::PrnnAbcRobust => Some(2),
            Self::PrnnAbcPaperRls => Some(1),
            Self::PrnnAbcNoRls => Some(0),
            _ => None,
        }
    }

    /// Whether it adapts its model.
    pub fn adaptive(self) -> bool {
        matches!(
            self,
            Self::PrnnAbc | Self::PrnnAbcRobust | Self::PrnnAbcPaperRls
        )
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
        };
        if s.u_min >= s.u_max {
            bail!("controller.u_max = {}: must be > u_min", s.u_max);
        }
        s.model
            .validate()
            .map_err(|e| anyhow::anyhow!("controller model: {e}"))?;
        Ok(s)
    }

    fn clip(&self, u: f64) -> f64 {
        u.clamp(self.u_min, self.u_max)
    }

    /// The backstepping terms and `B` of the controller's model at a measurement.
    fn terms(&self, m: &Measurement) -> (backstepping::BacksteppingTerms, f64) {
        let pole = PoleState {
            x1: m.state.x1,
            x2: m.state.x2,
        };
        let a = self.model.a(pole);
        let b = self.model.b(pole);
        let terms = backstepping::terms(pole.x1, pole.x2, &m.reference, a, self.c1, self.c2);
        (terms, b)
    }
}

/// `exact-qp`: `u = clip(-P/Q, u_min, u_max)` with `P = T B E`, `Q = T B^2 + R` (eq. 19-23,
/// ERRATA B.3), the limit of the network for an infinite rate, with a fixed model.
#[derive(Debug, Clone)]
pub struct ExactQp(pub BaselineSettings);

impl ControlLaw for ExactQp {
    fn control(&mut self, m: &Measurement) -> Result<Command> {
        let s = &self.0;
        let (terms, b) = s.terms(m);
        let qp = Qp::new(b, terms.e, s.t, s.r, s.u_min, s.u_max);
        Ok(Command {
            u: qp.solution(),
            u_raw: -qp.p / qp.q,
        })
    }
    fn advance(&mut self, _t: f64, _h: f64) -> Result<()> {
        Ok(())
    }
}

/// `saturated-backstepping`: `u = clip(-E/B, u_min, u_max)`, the QP's minimiser for `R = 0`
/// (ERRATA 11, B.3), with a fixed model.
#[derive(Debug, Clone)]
pub struct SaturatedBackstepping(pub BaselineSettings);

impl ControlLaw for SaturatedBackstepping {
    fn control(&mut self, m: &Measurement) -> Result<Command> {
        let (terms, b) = self.0.terms(m);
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
/// `u_ff = (x1d'' - a x1d) / b` that holds the linear model on the reference.
fn error_and_feedforward(lin: &PoleLinearisation, m: &Measurement) -> (Vector2<f64>, f64) {
    let r = &m.reference;
    (
        Vector2::new(m.state.x1 - r.x1d, m.state.x2 - r.x1d_dot),
        (r.x1d_ddot - lin.a * r.x1d) / lin.b,
    )
}

/// `lqr`: `u = clip(u_ff - K z)` with the infinite-horizon gain `K` of the exact ZOH
/// discretisation at the communication step (see [`crate::linear`]; weights
/// [`Weights::default`]). The gain is computed at the first step size the master uses.
#[derive(Debug, Clone)]
pub struct Lqr {
    settings: BaselineSettings,
    lin: PoleLinearisation,
    weights: Weights,
    gain: Option<(f64, RowVector2<f64>)>,
}

impl Lqr {
    /// The LQR baseline for the controller's model in `settings`.
    pub fn new(settings: BaselineSettings, weights: Weights) -> Self {
        Self {
            settings,
            lin: PoleLinearisation::of(&settings.model),
            weights,
            gain: None,
        }
    }

    /// The gain `K` for step `h` (s), `u = -K z`.
    pub fn gain(&mut self, h: f64) -> RowVector2<f64> {
        match self.gain {
            Some((h0, k)) if h0 == h => k,
            _ => {
                let k = dare(&self.lin.discretise(h), &self.weights).1;
                self.gain = Some((h, k));
                k
            }
        }
    }
}

impl ControlLaw for Lqr {
    fn control(&mut self, m: &Measurement) -> Result<Command> {
        let h = self.gain.map(|(h, _)| h).unwrap_or(1e-3);
        let k = self.gain(h);
        let (z, u_ff) = error_and_feedforward(&self.lin, m);
        let raw = u_ff - (k * z)[0];
        Ok(Command {
            u: self.settings.clip(raw),
            u_raw: raw,
        })
    }
    fn advance(&mut self, _t: f64, h: f64) -> Result<()> {
        self.gain(h);
        Ok(())
    }
}

/// Prediction settings of the `mpc` baseline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcSettings {
    /// Prediction step in s (the model is discretised exactly with ZOH at this step).
    pub step: f64,
    /// Horizon in prediction steps.
    pub horizon: usize,
    /// Stage weights (the terminal weight is the DARE solution for them).
    pub weights: Weights,
}

impl Default for MpcSettings {
    /// 12 steps of 40 ms: a 0.48 s horizon, about twice the unstable time constant `1/sqrt(a)`
    /// of the default model (0.25 s), with the LQR's weights. (25 steps of 20 ms give the same
    /// closed loop to within 2 % in settling time at three times the cost per solve.)
    fn default() -> Self {
        Self {
            step: 0.04,
            horizon: 12,
            weights: Weights::default(),
        }
    }
}

/// `mpc`: constrained linear MPC on the discretised linearisation.
///
/// Every communication period it solves, for the measured error `z0` and the feedforward
/// `u_ff` (held over the horizon),
///
/// ```text
/// min  sum_{k<N} (z_k' Q z_k + r v_k^2) + z_N' P z_N
/// s.t. z_{k+1} = Ad z_k + Bd v_k,   u_min - u_ff <= v_k <= u_max - u_ff
/// ```
///
/// with `P` the DARE solution (so the unconstrained first move is the LQR gain at the
/// prediction step), condensed to a dense QP in the moves `v` and solved by Clarabel; the
/// applied force is `u_ff + v_0`. The bound is a hard constraint of the QP.
///
/// Clarabel because it is pure Rust (nothing to build besides the crate, no BLAS or C toolchain),
/// permissively licensed, and an interior-point method that returns the solution to 1e-8
/// accuracy, so the bound holds to solver precision; OSQP (ADMM) warm-starts better but
/// satisfies constraints only to its primal tolerance. Clarabel has no primal-dual warm start (an
/// interior-point method gains little from one); the warm start here is the solver object kept
/// across periods: its KKT structure and symbolic factorisation are reused and only `q` and `b`
/// are updated in place (`update_q`, `update_b`).
pub struct Mpc {
    settings: BaselineSettings,
    lin: PoleLinearisation,
    prediction: Discrete,
    /// Maps `z0` to the QP's linear term `q = F z0`.
    f: DMatrix<f64>,
    solver: DefaultSolver<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    /// Solves and the interior-point iterations they took.
    pub solves: u64,
    /// Interior-point iterations over all solves.
    pub iterations: u64,
}

impl Mpc {
    /// The MPC for the controller's model and bounds in `settings`.
    pub fn new(settings: BaselineSettings, mpc: MpcSettings) -> Result<Self> {
        let lin = PoleLinearisation::of(&settings.model);
        let d = lin.discretise(mpc.step);
        let (p_terminal, _) = dare(&d, &mpc.weights);
        let n = mpc.horizon;
        let w = &mpc.weights;
        // Z = Sx z0 + Su V with Z = [z_1; ...; z_N].
        let mut sx = DMatrix::zeros(2 * n, 2);
        let mut su = DMatrix::zeros(2 * n, n);
        let mut power = nalgebra::Matrix2::identity();
        for k in 0..n {
            power = d.ad * power;
            sx.fixed_view_mut::<2, 2>(2 * k, 0).copy_from(&power);
            for j in 0..=k {
                let mut col = d.bd;
                for _ in j..k {
                    col = d.ad * col;
                }
                su.fixed_view_mut::<2, 1>(2 * k, j).copy_from(&col);
            }
        }
        let mut qbar = DMatrix::zeros(2 * n, 2 * n);
        for k in 0..n {
            let block = if k + 1 == n { p_terminal } else { w.q() };
            qbar.fixed_view_mut::<2, 2>(2 * k, 2 * k).copy_from(&block);
        }
        let h = (su.transpose() * &qbar * &su + DMatrix::identity(n, n) * w.r) * 2.0;
        let f = su.transpose() * &qbar * &sx * 2.0;
        // Upper triangle of H in CSC.
        let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
        for j in 0..n {
            for i in 0..=j {
                rowval.push(i);
                nzval.push(h[(i, j)]);
            }
            colptr.push(rowval.len());
        }
        let p = CscMatrix::new(n, n, colptr, rowval, nzval);
        // [I; -I] v <= [u_max - u_ff; u_ff - u_min].
        let (mut colptr, mut rowval, mut nzval) = (vec![0], Vec::new(), Vec::new());
        for j in 0..n {
            rowval.extend([j, n + j]);
            nzval.extend([1.0, -1.0]);
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(2 * n, n, colptr, rowval, nzval);
        let q = vec![0.0; n];
        let b: Vec<f64> = (0..2 * n)
            .map(|i| {
                if i < n {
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
            &p,
            &q,
            &a,
            &b,
            &[NonnegativeConeT(2 * n)],
            clarabel_settings,
        )
        .map_err(|e| anyhow::anyhow!("Clarabel set-up: {e:?}"))?;
        Ok(Self {
            settings,
            lin,
            prediction: d,
            f,
            solver,
            q,
            b,
            solves: 0,
            iterations: 0,
        })
    }

    /// The prediction model.
    pub fn prediction(&self) -> &Discrete {
        &self.prediction
    }

    /// Solves the QP for error `z0` and feedforward `u_ff` (N) and returns the optimal moves
    /// `v_0 .. v_{N-1}` in N (the forces are `u_ff + v_k`).
    pub fn solve(&mut self, z0: Vector2<f64>, u_ff: f64) -> Result<Vec<f64>> {
        let n = self.q.len();
        let q = &self.f * DVector::from_column_slice(z0.as_slice());
        self.q.copy_from_slice(q.as_slice());
        for i in 0..n {
            self.b[i] = self.settings.u_max - u_ff;
            self.b[n + i] = u_ff - self.settings.u_min;
        }
        if self.b[0] < 0.0 || self.b[n] < 0.0 {
            bail!("mpc: the feedforward {u_ff} N lies outside the bounds");
        }
        self.solver
            .update_q(&self.q)
            .map_err(|e| anyhow::anyhow!("Clarabel update_q: {e:?}"))?;
        self.solver
            .update_b(&self.b)
            .map_err(|e| anyhow::anyhow!("Clarabel update_b: {e:?}"))?;
        self.solver.solve();
        self.solves += 1;
        self.iterations += u64::from(self.solver.info.iterations);
        match self.solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => Ok(self.solver.solution.x.clone()),
            s => bail!("mpc: Clarabel returned {s:?}"),
        }
    }
}

impl ControlLaw for Mpc {
    fn control(&mut self, m: &Measurement) -> Result<Command> {
        let (z, u_ff) = error_and_feedforward(&self.lin, m);
        let v = self
            .solve(z, u_ff)
            .with_context(|| format!("at t = {} s", m.t))?;
        let raw = u_ff + v[0];
        Ok(Command {
            u: self.settings.clip(raw),
            u_raw: raw,
        })
    }
    fn advance(&mut self, _t: f64, _h: f64) -> Result<()> {
        Ok(())
    }
}

/// PRNN-ABC through an instance of the packaged FMU: sets `x1, x2, x2_dot, x1d, x1d_dot,
/// x1d_ddot`, reads `u` and `u_prnn`, and steps the FMU.
pub struct FmuLaw<'a> {
    instance: Instance<'a>,
    inputs: [u32; 6],
    outputs: [u32; 2],
}

impl<'a> FmuLaw<'a> {
    /// A new instance of `fmu` with the scenario's controller start values, `rls_mode` (if given)
    /// and the first measurement as its inputs at initialization.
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
        let mut law = Self {
            inputs: [
                vr("x1")?,
                vr("x2")?,
                vr("x2_dot")?,
                vr("x1d")?,
                vr("x1d_dot")?,
                vr("x1d_ddot")?,
            ],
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
            m.state.x1, m.state.x2, m.x2_dot, r.x1d, r.x1d_dot, r.x1d_ddot,
        ];
        self.instance.set_real(&self.inputs, &values)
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
    Ok(match kind {
        ControllerKind::ExactQp => Box::new(ExactQp(s)),
        ControllerKind::SaturatedBackstepping => Box::new(SaturatedBackstepping(s)),
        ControllerKind::Lqr => {
            let mut lqr = Lqr::new(s, Weights::default());
            lqr.gain(scenario.step_size);
            Box::new(lqr)
        }
        _ => Box::new(Mpc::new(s, MpcSettings::default())?),
    })
}
