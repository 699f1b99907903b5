//! The PRNN-ABC controller: backstepping terms, QP, PRNN and RLS put together as a sampled-data
//! controller that allocates nothing per step.
//!
//! # Sampled-data semantics
//! At a sample time `t` with inputs `x(t)` and reference `r(t)`:
//! - [`Controller::outputs`] is a pure function of the inputs, `phi(t)` and the current estimates:
//!   `u_prnn = (phi - P)/Q` (eq. 32), the applied `u = PR(u_prnn)` (ERRATA B.2) and
//!   `u_qp = clip(-P/Q)` (ERRATA B.3);
//! - [`Controller::step`] then integrates `phi` exactly over `[t, t+h]` with the same `P`, `Q`,
//!   updates the estimator with the interval that ended at `t`, and remembers the sample and the
//!   applied force for the next update.
//!
//! This is the other ordering than the one ERRATA B.4 proposes. B.4 updates the estimator,
//! computes `P`, `Q`, integrates `phi` over the period with them and only then outputs `u`, so
//! its output at `t` is taken from a `phi` already integrated towards the equilibrium for `x(t)`.
//! An FMI 2.0 co-simulation slave with direct feedthrough must give its outputs at `t` from the
//! inputs at `t` before `fmi2DoStep(t, h)`, which is where the integration belongs, so the output
//! here comes from `phi(t)`, integrated with the `P`, `Q` of `t - h`. In the interior the two
//! orderings differ little (`phi` decays at the rate `lambda` either way); on an active bound,
//! where `phi` tracks the moving equilibrium `P + Q u_max` at the rate `lambda/Q`, it costs a
//! one-sample lag. Measured at 1 ms with the default gains and `lambda = 1000` 1/s
//! (`tools/identification/tests/closed_loop.rs`, `output_ordering_costs_one_sample_on_an_active_bound`): from
//! 0.5 rad with a 10 N bound the applied force lies at most 0.146 N inside the bound while the
//! QP's force is on it (0.081 N with the B.4 ordering), from 1.0 rad with 30 N 0.315 N (0.099 N),
//! and the angle trajectories of the two orderings differ by at most 8.8e-4 and 1.7e-3 rad.

use crate::backstepping::{self, BacksteppingTerms};
use crate::error::{ParamError, Rule};
pub use crate::inputs::{saturate, Inputs, INPUT_LIMIT};
use crate::model::{a_b_from_theta, ModelParams, PoleState, Theta};
pub use crate::observer::{AccelerationSource, ForceSource, Sample};
use crate::prnn;
use crate::qp::Qp;
use crate::rls::{Rls, RlsParams};

/// The initial value of the network state `phi` (ERRATA B.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PhiStart {
    /// `phi(0) = 0`, as the paper implies: the first output is the unconstrained `-P/Q`.
    Zero = 0,
    /// `phi(0) = phi*(x0)`, the equilibrium for the initial state: no initial bound violation
    /// of `u_prnn` (the default).
    #[default]
    Warm = 1,
}

/// All controller parameters, with the defaults of the project.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerParams {
    /// Backstepping gain `c1` in 1/s; typical 5.
    pub c1: f64,
    /// Backstepping gain `c2` in 1/s; typical 5.
    pub c2: f64,
    /// Tracking weight `T` of the cost (eq. 19), dimensionless; typical 1.
    pub t: f64,
    /// Effort weight `R` of the cost (eq. 19) in (rad/s^2)^2/N^2; typical 0.01. The paper's
    /// stability proof assumes `R = 0` (eq. 60, ERRATA 11); with `R > 0` the QP minimiser is the
    /// backstepping force scaled by `T B^2 / (T B^2 + R)`, so keep `R` small against `T B^2`.
    pub r: f64,
    /// Network rate `lambda = 1/vartheta` in 1/s (ERRATA 6); typical 1000.
    pub prnn_rate: f64,
    /// Lower force bound in N; typical -10.
    pub u_min: f64,
    /// Upper force bound in N; typical 10.
    pub u_max: f64,
    /// The controller's model (and the estimator's initial values).
    pub model: ModelParams,
    /// Estimator settings.
    pub rls: RlsParams,
    /// Source of the acceleration for the estimator.
    pub acceleration_source: AccelerationSource,
    /// Initial network state.
    pub phi_start: PhiStart,
    /// Which force the estimator's regressor takes for the last step (tunable).
    pub force_source: ForceSource,
}

impl Default for ControllerParams {
    fn default() -> Self {
        Self {
            c1: 5.0,
            c2: 5.0,
            t: 1.0,
            r: 0.01,
            prnn_rate: 1000.0,
            u_min: -10.0,
            u_max: 10.0,
            model: ModelParams::default(),
            rls: RlsParams::default(),
            acceleration_source: AccelerationSource::default(),
            phi_start: PhiStart::default(),
            force_source: ForceSource::default(),
        }
    }
}

impl ControllerParams {
    /// Checks the gains and bounds that may change between steps against [`crate::limits`]
    /// (`c1, c2` in [1e-6, 1e6] 1/s, `T, R` in [1e-12, 1e12], `prnn_rate` in [1e-6, 1e12] 1/s,
    /// `|u_min|, |u_max| <= 1e12` N) and `u_min < u_max`. The limits keep every derived quantity
    /// finite.
    pub fn validate_tunable(&self) -> Result<(), ParamError> {
        self.validate_tunable_blaming(&|_| false)
    }

    /// [`ControllerParams::validate_tunable`], where `was_set(name)` tells which parameter to
    /// name when `u_min` and `u_max` cross: the one that was set.
    pub fn validate_tunable_blaming(
        &self,
        was_set: &dyn Fn(&str) -> bool,
    ) -> Result<(), ParamError> {
        use crate::limits::*;
        C1.check(self.c1)?;
        C2.check(self.c2)?;
        T.check(self.t)?;
        R.check(self.r)?;
        PRNN_RATE.check(self.prnn_rate)?;
        U_MIN.check(self.u_min)?;
        U_MAX.check(self.u_max)?;
        if self.u_min >= self.u_max {
            return Err(crate::error::blame_crossed(
                ("u_min", self.u_min),
                ("u_max", self.u_max),
                was_set,
            ));
        }
        Ok(())
    }

    /// Checks every parameter (see [`ControllerParams::validate_tunable`],
    /// [`ModelParams::validate`], [`RlsParams::validate`]); in the robust and the disturbance
    /// mode the initial estimates must lie inside the projection box.
    pub fn validate(&self) -> Result<(), ParamError> {
        self.validate_blaming(&|_| false)
    }

    /// [`ControllerParams::validate`], where `was_set(name)` tells which parameter to name when
    /// two bounds cross: the one that was set.
    pub fn validate_blaming(&self, was_set: &dyn Fn(&str) -> bool) -> Result<(), ParamError> {
        self.validate_tunable_blaming(was_set)?;
        self.model.validate()?;
        self.rls.validate(was_set)?;
        if self.rls.mode.projects() {
            let th = self.model.theta();
            for (name, v, lo, hi) in [
                ("l", th[1], self.rls.theta2_min, self.rls.theta2_max),
                ("m_c", th[2], self.rls.theta3_min, self.rls.theta3_max),
            ] {
                if !(lo..=hi).contains(&v) {
                    let value = if name == "l" {
                        self.model.l
                    } else {
                        self.model.m_c
                    };
                    return Err(ParamError::new(
                        name,
                        value,
                        Rule::EstimateOutsideBox {
                            estimate: v,
                            lo,
                            hi,
                        },
                    ));
                }
            }
        }
        Ok(())
    }
}

/// `A`, `B` and `E` beyond this magnitude are saturated.
pub const TERM_LIMIT: f64 = 1e100;

/// The controller's outputs at a sample time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outputs {
    /// Applied force `PR((phi - P)/Q)` in N, always within `[u_min, u_max]`.
    pub u: f64,
    /// Raw network output `(phi - P)/Q` in N (eq. 32).
    pub u_prnn: f64,
    /// Exact QP solution `clip(-P/Q)` in N with the current estimates.
    pub u_qp: f64,
    /// Network state `phi`.
    pub phi: f64,
    /// Backstepping terms (S1 in rad, S2 in rad/s, V).
    pub terms: BacksteppingTerms,
    /// Current estimates `theta-hat`.
    pub theta: Theta,
    /// Current disturbance estimate `d-hat` in rad/s^2 (0 outside the disturbance mode).
    pub d_hat: f64,
}

/// The controller: parameters and the complete dynamic state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Controller {
    /// Parameters (validated at construction).
    pub params: ControllerParams,
    /// Network state `phi`.
    pub phi: f64,
    /// Estimator.
    pub rls: Rls,
    /// The last sample, if a step has been taken.
    pub previous: Option<Sample>,
    /// How many estimator updates with [`ForceSource::Input`] took the command because the
    /// measured force was not finite (saturates at `u32::MAX`).
    pub substituted_forces: u32,
}

impl Controller {
    /// A controller with validated parameters, `phi = 0` and the estimates at the model values.
    pub fn new(params: ControllerParams) -> Result<Self, ParamError> {
        params.validate()?;
        Ok(Self {
            params,
            phi: 0.0,
            rls: Rls::new(params.rls, params.model.theta()),
            previous: None,
            substituted_forces: 0,
        })
    }

    /// Sets the initial network state for the first inputs according to `phi_start`.
    pub fn initialize(&mut self, inputs: &Inputs) {
        self.phi = match self.params.phi_start {
            PhiStart::Zero => 0.0,
            PhiStart::Warm => prnn::equilibrium(&self.qp(inputs).1),
        };
    }

    /// The backstepping terms and the QP for `inputs` with the current estimates.
    ///
    /// Robust to any finite input: the inputs are saturated at +-[`INPUT_LIMIT`], and `A`, `B`
    /// and `E` at +-[`TERM_LIMIT`] (NaN, from an estimate that made the model singular, counts as
    /// 0), so with the validated parameter ranges every output is finite.
    pub fn qp(&self, inputs: &Inputs) -> (BacksteppingTerms, Qp) {
        let p = &self.params;
        let inputs = inputs.saturated();
        let x = PoleState {
            x1: inputs.x1,
            x2: inputs.x2,
        };
        let theta = &self.rls.theta;
        // A-hat + d-hat: the disturbance estimate (0 outside the disturbance mode) enters the
        // law where the plant's d enters x2' (beyond the paper).
        let (a, b) = a_b_from_theta(theta, p.model.g, x);
        let a = saturate(a + self.rls.d_hat, TERM_LIMIT);
        let b = saturate(b, TERM_LIMIT);
        let mut terms = backstepping::terms(inputs.x1, inputs.x2, &inputs.reference, a, p.c1, p.c2);
        terms.e = saturate(terms.e, TERM_LIMIT);
        (terms, Qp::new(b, terms.e, p.t, p.r, p.u_min, p.u_max))
    }

    /// The outputs for `inputs` at the current state (pure).
    pub fn outputs(&self, inputs: &Inputs) -> Outputs {
        self.outputs_and_qp(inputs).0
    }

    /// The outputs for `inputs` at the current state and the QP they come from, which
    /// [`Controller::step_with_qp`] takes so that a period evaluates the law once.
    #[inline(always)]
    pub fn outputs_and_qp(&self, inputs: &Inputs) -> (Outputs, Qp) {
        let (terms, qp) = self.qp(inputs);
        let u_prnn = prnn::raw_output(self.phi, &qp);
        let outputs = Outputs {
            u: qp.project(u_prnn),
            u_prnn,
            u_qp: qp.solution(),
            phi: self.phi,
            terms,
            theta: self.rls.theta,
            d_hat: self.rls.d_hat,
        };
        (outputs, qp)
    }

    /// Advances the controller over `[t, t+h]` from the inputs at `t` (`h` in s, > 0): the exact
    /// network flow with `P`, `Q` frozen at `t`, then the estimator update for the step that
    /// ended at `t`.
    pub fn step(&mut self, inputs: &Inputs, h: f64) {
        let (_, qp) = self.qp(inputs);
        self.step_with_qp(inputs, &qp, h);
    }

    /// [`Controller::step`] with the QP of these inputs at the current state, as
    /// [`Controller::outputs_and_qp`] returned it (the same bits as computing it again).
    /// With [`ForceSource::Input`] no force is measured here, so the update takes the command
    /// and counts a substitution (use [`Controller::step_with_force`]).
    pub fn step_with_qp(&mut self, inputs: &Inputs, qp: &Qp, h: f64) {
        self.step_with_force(inputs, qp, h, f64::NAN);
    }

    /// [`Controller::step_with_qp`] with `u_applied`, the measured force in N that acted on the
    /// plant over the step that ends at these inputs. The estimator takes it when
    /// [`ControllerParams::force_source`] is [`ForceSource::Input`] and it is finite; with
    /// [`ForceSource::Command`] it is ignored. A non-finite `u_applied` in the input mode takes
    /// the command for that update and counts in [`Controller::substituted_forces`].
    pub fn step_with_force(&mut self, inputs: &Inputs, qp: &Qp, h: f64, u_applied: f64) {
        let inputs = &inputs.saturated();
        let u = qp.project(prnn::raw_output(self.phi, qp));
        self.phi = prnn::flow(self.phi, qp, self.params.prnn_rate, h);
        let applied = match self.params.force_source {
            ForceSource::Command => None,
            ForceSource::Input if u_applied.is_finite() => Some(saturate(u_applied, INPUT_LIMIT)),
            ForceSource::Input => {
                if self.previous.is_some() {
                    self.substituted_forces = self.substituted_forces.saturating_add(1);
                }
                None
            }
        };
        crate::observer::update_with_force(
            &mut self.rls,
            self.previous.as_ref(),
            self.params.acceleration_source,
            self.params.model.g,
            inputs,
            applied,
        );
        self.previous = Some(Sample {
            x1: inputs.x1,
            x2: inputs.x2,
            u,
            h,
        });
    }

    /// Replaces the tunable gains, bounds and force source (validated first; on error nothing
    /// changes).
    pub fn set_tunable(&mut self, tunable: &ControllerParams) -> Result<(), ParamError> {
        let mut p = self.params;
        p.c1 = tunable.c1;
        p.c2 = tunable.c2;
        p.t = tunable.t;
        p.r = tunable.r;
        p.prnn_rate = tunable.prnn_rate;
        p.u_min = tunable.u_min;
        p.u_max = tunable.u_max;
        p.force_source = tunable.force_source;
        p.validate_tunable()?;
        self.params = p;
        Ok(())
    }
}
